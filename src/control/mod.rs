//! Controllers and excitations, and the loop that drives a plant and records the contract's
//! table: PID with feedforward and co-contraction (`pid`), reference trajectories
//! (`reference`), open-loop pressure excitations (`excite`), variance-regularised control
//! with a GP forward model (`vrc`, Eq. 3.19).

pub mod excite;
pub mod pid;
pub mod reference;
pub mod vrc;

use crate::data::{ColumnData, Table, N_JOINTS, N_MUSCLES};
use crate::plant::Plant;

pub use excite::Excitation;
pub use pid::{JointGains, Pid};
pub use reference::{Reference, ReferenceError};

/// What decides the desired pressures at each control step.
pub enum Driver {
    OpenLoop(Excitation),
    Track {
        pid: Box<Pid>,
        reference: Reference,
    },
    /// VRC towards the reference's angles one control period ahead.
    Vrc {
        vrc: Box<vrc::Vrc>,
        reference: Reference,
    },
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

/// `steps` control steps of pam's arm `cfg` tracking the named reference with the
/// hand-tuned PID, its noise from `seed`: the tracking data the library's tests and the
/// VRC bench fit to (`pam record --excite pid:REF` in one call).
pub fn record_tracking(
    cfg: &crate::plant::PlantConfig,
    reference: &str,
    steps: usize,
    seed: u64,
) -> Table {
    let mut arm = crate::plant::SimArm::new(cfg, seed);
    let pid = Pid::new(
        pid::hand_tuned(),
        arm.pressure_range(),
        arm.control_period(),
    );
    let mut drv = Driver::Track {
        pid: Box::new(pid),
        reference: Reference::named(reference).expect("a named reference"),
    };
    run(&mut arm, &mut drv, steps, |_| {})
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
    run_with(plant, driver, steps, |k, _| progress(k))
}

/// [`run`], with `progress` also given the running tracking error when there is a
/// reference: the root mean square of `q - q_ref` over the joints and the steps so far (deg).
/// It is called every 100 steps and at the end.
pub fn run_with(
    plant: &mut dyn Plant,
    driver: &mut Driver,
    steps: usize,
    mut progress: impl FnMut(usize, Option<f64>),
) -> Table {
    let (p_min, p_max) = plant.pressure_range();
    let mut t = Vec::with_capacity(steps);
    let cols = |n: usize| -> Vec<Vec<f64>> { (0..n).map(|_| Vec::with_capacity(steps)).collect() };
    let (mut q, mut p, mut pd) = (cols(N_JOINTS), cols(N_MUSCLES), cols(N_MUSCLES));
    let mut qr: Vec<Vec<f64>> = vec![Vec::new(); N_JOINTS];
    // VRC's predictions: mean and variance of q[t+1] per joint, solver iterations.
    let (mut pm, mut pv, mut it) = (cols(N_JOINTS), cols(N_JOINTS), cols(N_JOINTS));
    let dt = plant.control_period();
    let mut sq_err = 0.0;
    let running = |sq: f64, k: usize| (k > 0).then(|| (sq / (k * N_JOINTS) as f64).sqrt());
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
            Driver::Vrc { vrc, reference } => {
                let r = reference.at(obs.t);
                for j in 0..N_JOINTS {
                    qr[j].push(r.q[j]);
                }
                let refs: Vec<[f64; N_JOINTS]> = (1..=vrc.horizon())
                    .map(|k| reference.at(obs.t + k as f64 * dt).q)
                    .collect();
                let out = vrc.step_ahead(&obs, &refs);
                for j in 0..N_JOINTS {
                    pm[j].push(out.mean[j]);
                    pv[j].push(out.var[j]);
                    it[j].push(out.iterations[j] as f64);
                }
                out.p_des
            }
        };
        let applied = plant.step(&cmd);
        if let Driver::Vrc { vrc, .. } = driver {
            vrc.applied(&applied);
        }
        t.push(obs.t);
        for j in 0..N_JOINTS {
            q[j].push(obs.q[j]);
        }
        for m in 0..N_MUSCLES {
            p[m].push(obs.p[m]);
            pd[m].push(applied[m]);
        }
        if !qr[0].is_empty() {
            sq_err += (0..N_JOINTS)
                .map(|j| (obs.q[j] - qr[j][k]).to_degrees().powi(2))
                .sum::<f64>();
        }
        if k % 100 == 99 {
            progress(k + 1, running(sq_err, qr[0].len()));
        }
    }
    progress(steps, running(sq_err, qr[0].len()));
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
    if matches!(driver, Driver::Track { .. } | Driver::Vrc { .. }) {
        for (j, v) in qr.into_iter().enumerate() {
            table.set(&format!("q_ref_{j}"), ColumnData::F64(v));
        }
    }
    if matches!(driver, Driver::Vrc { .. }) {
        for (j, ((m, v), i)) in pm.into_iter().zip(pv).zip(it).enumerate() {
            table.set_f64(&format!("q_pred_{j}"), m);
            table.set_f64(&format!("q_pred_var_{j}"), v);
            table.set(
                &format!("vrc_iterations_{j}"),
                ColumnData::I64(i.into_iter().map(|x| x as i64).collect()),
            );
        }
    }
    table
}

/// How well a recorded run tracked its reference, per joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingSummary {
    /// Root mean squared `q - q_ref` (deg).
    pub rmse_deg: f64,
    /// Share of the steps with `|q - q_ref| <= 1 deg` (Fig. 3.4's band).
    pub within_1deg: f64,
    /// Mean of the predicted standard deviation `sqrt(q_pred_var)` (deg; NaN without it).
    pub mean_pred_sd_deg: f64,
}

/// [`TrackingSummary`] of each joint of a run with `q_j` and `q_ref_j` (NaN where a column
/// is missing or the table is empty).
pub fn tracking_summary(table: &Table) -> Vec<TrackingSummary> {
    (0..N_JOINTS)
        .map(|j| {
            let nan = TrackingSummary {
                rmse_deg: f64::NAN,
                within_1deg: f64::NAN,
                mean_pred_sd_deg: f64::NAN,
            };
            let (Some(q), Some(r)) = (
                table.f64(&format!("q_{j}")),
                table.f64(&format!("q_ref_{j}")),
            ) else {
                return nan;
            };
            if q.is_empty() {
                return nan;
            }
            let n = q.len() as f64;
            let err: Vec<f64> = q.iter().zip(r).map(|(a, b)| (a - b).to_degrees()).collect();
            let sd = table.f64(&format!("q_pred_var_{j}")).map_or(f64::NAN, |v| {
                v.iter()
                    .map(|x| x.max(0.0).sqrt().to_degrees())
                    .sum::<f64>()
                    / n
            });
            TrackingSummary {
                rmse_deg: (err.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
                within_1deg: err.iter().filter(|e| e.abs() <= 1.0).count() as f64 / n,
                mean_pred_sd_deg: sd,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The running error handed to the progress callback ends at the table's own RMS of
    /// `q - q_ref`, and open loop has none.
    #[test]
    fn the_running_tracking_error_is_the_tables() {
        let cfg = crate::plant::PlantConfig::preset("ideal").unwrap();
        let mut arm = crate::plant::SimArm::new(&cfg, 3);
        let pid = Pid::new(
            pid::hand_tuned(),
            arm.pressure_range(),
            arm.control_period(),
        );
        let mut drv = Driver::Track {
            pid: Box::new(pid),
            reference: Reference::named("triangle").unwrap(),
        };
        let mut last = None;
        let mut calls = 0;
        let table = run_with(&mut arm, &mut drv, 250, |_, e| {
            last = e;
            calls += 1;
        });
        assert_eq!(calls, 3);
        let mut sq = 0.0;
        for j in 0..N_JOINTS {
            let (q, r) = (
                table.f64(&format!("q_{j}")).unwrap(),
                table.f64(&format!("q_ref_{j}")).unwrap(),
            );
            sq += q
                .iter()
                .zip(r)
                .map(|(a, b)| (a - b).to_degrees().powi(2))
                .sum::<f64>();
        }
        let rms = (sq / (250 * N_JOINTS) as f64).sqrt();
        assert!(
            (last.unwrap() - rms).abs() < 1e-9 * rms,
            "{last:?} against {rms}"
        );
        let s = tracking_summary(&table);
        let from_summary =
            (s.iter().map(|x| x.rmse_deg.powi(2)).sum::<f64>() / N_JOINTS as f64).sqrt();
        assert!((from_summary - rms).abs() < 1e-9 * rms);

        let mut arm = crate::plant::SimArm::new(&cfg, 3);
        let mut open = Driver::OpenLoop(Excitation::new(excite::Kind::Slow, 2.0, 1));
        run_with(&mut arm, &mut open, 150, |_, e| assert!(e.is_none()));
    }
}
