//! Controllers and excitations, and the loop that drives a plant and records the contract's
//! table: PID with feedforward and co-contraction (`pid`), reference trajectories
//! (`reference`), open-loop pressure excitations (`excite`).

pub mod excite;
pub mod pid;
pub mod reference;

use crate::data::{ColumnData, Table, N_JOINTS, N_MUSCLES};
use crate::plant::Plant;

pub use excite::Excitation;
pub use pid::{JointGains, Pid};
pub use reference::{Reference, ReferenceError};

/// What decides the desired pressures at each control step.
pub enum Driver {
    OpenLoop(Excitation),
    Track { pid: Box<Pid>, reference: Reference },
}

/// `secs` seconds at 100 Hz of pam's arm `cfg` under the `random` excitation, its noise and
/// excitation from `seed`: the recording the library's tests fit to.
#[cfg(test)]
pub(crate) fn record_random(cfg: &crate::plant::PlantConfig, secs: f64, seed: u64) -> Table {
    let ex = Excitation::new(excite::Kind::Random, secs, seed);
    let mut plant = crate::plant::SimArm::new(cfg, seed);
    run(
        &mut plant,
        &mut Driver::OpenLoop(ex),
        (secs * 100.0) as usize,
        |_| {},
    )
}

/// Runs `plant` for `steps` control steps and returns one row per step: the measurement at t,
/// the pressures applied from t on, and the reference when tracking. `progress` is called
/// with the number of steps done (for a progress bar).
pub fn run(
    plant: &mut dyn Plant,
    driver: &mut Driver,
    steps: usize,
    mut progress: impl FnMut(usize),
) -> Table {
    let (p_min, p_max) = plant.pressure_range();
    let mut t = Vec::with_capacity(steps);
    let cols = |n: usize| -> Vec<Vec<f64>> { (0..n).map(|_| Vec::with_capacity(steps)).collect() };
    let (mut q, mut p, mut pd) = (cols(N_JOINTS), cols(N_MUSCLES), cols(N_MUSCLES));
    let mut qr: Vec<Vec<f64>> = vec![Vec::new(); N_JOINTS];
    for k in 0..steps {
        let obs = plant.observe().clone();
        let cmd = match driver {
            Driver::OpenLoop(e) => e.at(obs.t, &p_min, &p_max),
            Driver::Track { pid, reference } => {
                let r = reference.at(obs.t);
                for j in 0..N_JOINTS {
                    qr[j].push(r.q[j]);
                }
                pid.step(&obs.q, &r)
            }
        };
        let applied = plant.step(&cmd);
        t.push(obs.t);
        for j in 0..N_JOINTS {
            q[j].push(obs.q[j]);
        }
        for m in 0..N_MUSCLES {
            p[m].push(obs.p[m]);
            pd[m].push(applied[m]);
        }
        if k % 1000 == 999 {
            progress(k + 1);
        }
    }
    progress(steps);
    let mut table = Table::new();
    table.set_f64("t", t);
    for (j, v) in q.into_iter().enumerate() {
        table.set_f64(&format!("q_{j}"), v);
    }
    for (m, v) in p.into_iter().enumerate() {
        table.set_f64(&format!("p_{m}"), v);
    }
    for (m, v) in pd.into_iter().enumerate() {
        table.set_f64(&format!("p_des_{m}"), v);
    }
    if matches!(driver, Driver::Track { .. }) {
        for (j, v) in qr.into_iter().enumerate() {
            table.set(&format!("q_ref_{j}"), ColumnData::F64(v));
        }
    }
    table
}
