//! Controller tuning by Bayesian optimisation on the (simulated) robot: Algorithm 1 of the
//! thesis (Section 2.3.4). For each joint in turn, the seven parameters
//! `theta_i = [kP, kD, kI, kpos, kvel, kacc, p0]` (Eq. 2.20) of its PID with feedforward and
//! co-contraction are tuned by BO ([`crate::bo`]) within box bounds, while the other joints
//! keep their hand-tuned gains (joints not yet tuned) or the best gains found (joints
//! already tuned). Each trial tracks the reference on a fresh plant and measures, for the
//! joint being tuned,
//!
//! - `L_pos = sum_t (q_t - q_des_t)^2` (Eq. 2.15),
//! - `L_vel = sum_t (dq_t - dq_des_t)^2` (Eq. 2.16), `dq` by a backward difference of the
//!   measured angle as the controller sees it,
//! - `L_act = sum_t max(|u_t| - 1, 0)` (Eq. 2.17), `u` the control signal before the
//!   co-contraction mapping saturates it,
//!
//! kept separately so that trials can be re-weighted later; BO minimises
//! `L = w_pos L_pos + w_vel L_vel + w_act L_act` (Eq. 2.18), its surrogate modelling `log L`
//! (losses span decades between good and oscillating trials). No safety measure beyond the
//! pressure ranges and the parameter bounds: a trial whose tracking error passes
//! [`UNSTABLE_ERROR_RAD`] is marked unstable and still scored (the arm survives it).
//!
//! Determinism: the BO of joint `j` is seeded with `(seed, j)` and the plant of each trial
//! with `(seed, j, iteration)`, so a run is a function of its settings; a run resumed from
//! its trial log replays the logged trials into the optimiser and continues exactly as the
//! uninterrupted run would have.

pub mod bounds;
pub mod log;
pub mod pareto;

use crate::bo::{BoOptions, Optimizer, Space};
use crate::control::{JointGains, Pid, Reference};
use crate::data::N_JOINTS;
use crate::plant::{Plant, PlantConfig, SimArm};
use crate::rng::Rng;

/// A tracking error beyond this (rad, 45 deg) at any time marks a trial unstable.
pub const UNSTABLE_ERROR_RAD: f64 = std::f64::consts::FRAC_PI_4;

/// The parameter names of Eq. 2.20, in order.
pub const PARAMS: [&str; 7] = ["kp", "kd", "ki", "kpos", "kvel", "kacc", "p0"];

/// Default bounds of theta (the theta_lim of Algorithm 1) for the simulated arm: wide enough
/// to contain the hand-tuned gains several times over, narrow enough that the worst trial
/// stays a bounded oscillation.
pub const DEFAULT_BOUNDS: [(f64, f64); 7] = [
    (0.0, 4.0),
    (0.0, 0.3),
    (0.0, 10.0),
    (0.0, 2.0),
    (0.0, 0.3),
    (0.0, 0.02),
    (0.1, 0.9),
];

/// The weights of Eq. 2.18.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    pub pos: f64,
    pub vel: f64,
    pub act: f64,
}

impl Default for Weights {
    /// Velocity errors are about ten times the position errors in rad/s against rad on the
    /// hitting motion, so their squares get a hundredth of the weight.
    fn default() -> Self {
        Weights {
            pos: 1.0,
            vel: 0.01,
            act: 1.0,
        }
    }
}

/// The losses of one trial for the tuned joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Losses {
    pub pos: f64,
    pub vel: f64,
    pub act: f64,
    /// Control steps of the trial (`L_pos / steps` is the mean squared error).
    pub steps: usize,
    pub unstable: bool,
}

impl Losses {
    /// Eq. 2.18.
    pub fn weighted(&self, w: &Weights) -> f64 {
        w.pos * self.pos + w.vel * self.vel + w.act * self.act
    }

    /// Root mean squared position error (rad), the measure of Table 2.2.
    pub fn rmse(&self) -> f64 {
        (self.pos / self.steps.max(1) as f64).sqrt()
    }
}

/// Tracks `reference` for `duration` s on a fresh plant with `gains`, and returns the
/// losses of every joint (Eqs. 2.15-2.17).
pub fn track_all(
    cfg: &PlantConfig,
    gains: &[JointGains; N_JOINTS],
    reference: &Reference,
    duration: f64,
    seed: u64,
) -> [Losses; N_JOINTS] {
    let mut plant = SimArm::new(cfg, seed);
    let dt = plant.control_period();
    let mut pid = Pid::new(*gains, plant.pressure_range(), dt);
    let steps = (duration / dt).round().max(1.0) as usize;
    let mut out = [Losses {
        pos: 0.0,
        vel: 0.0,
        act: 0.0,
        steps,
        unstable: false,
    }; N_JOINTS];
    let mut prev_q: Option<[f64; N_JOINTS]> = None;
    for _ in 0..steps {
        let obs = plant.observe().clone();
        let r = reference.at(obs.t);
        let cmd = pid.step(&obs.q, &r);
        for (j, l) in out.iter_mut().enumerate() {
            let q = obs.q[j];
            let dq = prev_q.map_or(0.0, |p| (q - p[j]) / dt);
            let e = q - r.q[j];
            l.pos += e * e; // Eq. 2.15
            l.vel += (dq - r.dq[j]).powi(2); // Eq. 2.16
            l.act += (pid.last_u[j].abs() - 1.0).max(0.0); // Eq. 2.17
            if !e.is_finite() || e.abs() > UNSTABLE_ERROR_RAD {
                l.unstable = true;
            }
        }
        prev_q = Some(obs.q);
        plant.step(&cmd);
    }
    for l in &mut out {
        if !(l.pos.is_finite() && l.vel.is_finite() && l.act.is_finite()) {
            // A diverged simulation: the worst trial there can be, and marked so.
            (l.pos, l.vel, l.act, l.unstable) =
                (f64::MAX / 4.0, f64::MAX / 4.0, f64::MAX / 4.0, true);
        }
    }
    out
}

/// The losses of joint `joint` alone (see [`track_all`]).
pub fn track(
    cfg: &PlantConfig,
    gains: &[JointGains; N_JOINTS],
    reference: &Reference,
    duration: f64,
    joint: usize,
    seed: u64,
) -> Losses {
    track_all(cfg, gains, reference, duration, seed)[joint]
}

/// What a tuning run does.
#[derive(Debug, Clone)]
pub struct Spec {
    pub plant: PlantConfig,
    pub reference: Reference,
    pub duration: f64,
    /// Joints to tune, in order (Algorithm 1 goes 0, 1, 2, 3).
    pub joints: Vec<usize>,
    /// Trials per joint (N_it).
    pub trials: usize,
    /// Random trials at the start of each joint's BO (Algorithm 1's uniformrand).
    pub initial: usize,
    pub bounds: [(f64, f64); 7],
    pub weights: Weights,
    /// theta_man: the gains of joints not yet tuned.
    pub initial_gains: [JointGains; N_JOINTS],
    pub seed: u64,
}

/// One trial: a row of the trial log.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    pub joint: usize,
    pub iteration: usize,
    pub theta: [f64; 7],
    pub losses: Losses,
    /// Eq. 2.18 with the run's weights.
    pub loss: f64,
    /// The plant's seed for this trial.
    pub seed: u64,
}

/// Per trial, the smallest weighted loss of its joint up to and including it (Fig. 2.12).
/// Trials of one joint are consecutive, as [`run`] makes them.
pub fn best_so_far(trials: &[Trial]) -> Vec<f64> {
    let mut best: Vec<f64> = Vec::with_capacity(trials.len());
    for (i, t) in trials.iter().enumerate() {
        let prev = (i > 0 && trials[i - 1].joint == t.joint).then(|| best[i - 1]);
        best.push(prev.map_or(t.loss, |b| b.min(t.loss)));
    }
    best
}

/// The plant seed of trial `iteration` of joint `joint`.
pub fn trial_seed(seed: u64, joint: usize, iteration: usize) -> u64 {
    Rng::stream(seed, 1 + (joint as u64) * 100_000 + iteration as u64).next_u64()
}

/// Why a tuning run stopped.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    #[error(transparent)]
    Bo(#[from] crate::bo::BoError),
    #[error(
        "trial {k} of the log (joint {}, iteration {}) is not the one these settings ask for \
         (joint {}, iteration {}): the log was made with other settings",
        logged.0, logged.1, asked.0, asked.1
    )]
    NotThisRun {
        k: usize,
        logged: (usize, usize),
        asked: (usize, usize),
    },
    #[error("the log has {logged} trials, more than these settings make ({made})")]
    LongerLog { logged: usize, made: usize },
    /// Writing the log after a trial failed.
    #[error(transparent)]
    Log(#[from] crate::data::FileError),
}

/// Algorithm 1. `logged` are trials of an earlier, interrupted run with the same spec, in
/// order: they are replayed into the optimisers instead of being run again (each must be the
/// point the optimiser asks for, else the log belongs to other settings). `on_trial` is
/// called after every new trial (to write the log); an error from it stops the run. Returns
/// every trial and the final gains (the best trial's theta for every tuned joint).
pub fn run(
    spec: &Spec,
    logged: &[Trial],
    mut on_trial: impl FnMut(&[Trial]) -> Result<(), crate::data::FileError>,
) -> Result<(Vec<Trial>, [JointGains; N_JOINTS]), TuneError> {
    let mut gains = spec.initial_gains;
    let mut trials: Vec<Trial> = Vec::with_capacity(spec.joints.len() * spec.trials);
    let (lo, hi): (Vec<f64>, Vec<f64>) = spec.bounds.iter().copied().unzip();
    for (jn, &joint) in spec.joints.iter().enumerate() {
        let space = Space::new(lo.clone(), hi.clone())?;
        let opts = BoOptions {
            initial: spec.initial,
            seed: Rng::stream(spec.seed, joint as u64).next_u64(),
            ..BoOptions::default()
        };
        let mut bo = Optimizer::new(space, opts)?;
        let mut best: Option<(f64, [f64; 7])> = None;
        for it in 0..spec.trials {
            let x = bo.ask();
            let theta: [f64; 7] = std::array::from_fn(|k| x[k]);
            let k = jn * spec.trials + it;
            let trial = match logged.get(k) {
                Some(t) => {
                    if t.joint != joint || t.iteration != it || t.theta != theta {
                        return Err(TuneError::NotThisRun {
                            k,
                            logged: (t.joint, t.iteration),
                            asked: (joint, it),
                        });
                    }
                    t.clone()
                }
                None => {
                    let mut g = gains;
                    g[joint] = JointGains::from_array(theta);
                    let seed = trial_seed(spec.seed, joint, it);
                    let losses =
                        track(&spec.plant, &g, &spec.reference, spec.duration, joint, seed);
                    Trial {
                        joint,
                        iteration: it,
                        theta,
                        losses,
                        loss: losses.weighted(&spec.weights),
                        seed,
                    }
                }
            };
            // The surrogate models log L: losses span decades between a good trial and an
            // oscillating one, and a GP fits their logarithm far better.
            bo.tell(x, trial.loss.max(1e-300).ln())?;
            if best.is_none_or(|(b, _)| trial.loss < b) {
                best = Some((trial.loss, theta));
            }
            let replayed = k < logged.len();
            trials.push(trial);
            if !replayed {
                on_trial(&trials)?;
            }
        }
        if let Some((_, theta)) = best {
            gains[joint] = JointGains::from_array(theta);
        }
    }
    if logged.len() > trials.len() {
        return Err(TuneError::LongerLog {
            logged: logged.len(),
            made: trials.len(),
        });
    }
    Ok((trials, gains))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plant() -> PlantConfig {
        PlantConfig::preset("ideal").unwrap()
    }

    #[test]
    fn losses_follow_their_definitions() {
        // Eq. 2.15 by hand: with zero gains and a zero reference the arm rests, so the
        // losses are those of its resting pose (gravity pulls it away from zero slightly).
        let g = [JointGains::from_array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5]); N_JOINTS];
        let l = track(&plant(), &g, &Reference::named("hit").unwrap(), 0.5, 0, 1);
        assert_eq!(l.steps, 50);
        assert!(l.act == 0.0, "u = 0 is inside [-1, 1]: {l:?}");
        // A large gain drives |u| past 1 on the hit: L_act counts the excess.
        let mut g2 = crate::control::pid::hand_tuned();
        g2[0].kp = 50.0;
        let l2 = track(&plant(), &g2, &Reference::named("hit").unwrap(), 5.0, 0, 1);
        assert!(l2.act > 0.0, "{l2:?}");
        let w = Weights {
            pos: 2.0,
            vel: 0.5,
            act: 3.0,
        };
        assert_eq!(l2.weighted(&w), 2.0 * l2.pos + 0.5 * l2.vel + 3.0 * l2.act);
        assert!((l2.rmse() - (l2.pos / l2.steps as f64).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn hand_tuned_tracks_the_hit_and_a_wild_gain_does_not() {
        let r = Reference::named("hit").unwrap();
        let good = track(&plant(), &crate::control::pid::hand_tuned(), &r, 5.0, 1, 1);
        assert!(!good.unstable && good.rmse() < 0.1, "{good:?}");
        let mut g = crate::control::pid::hand_tuned();
        g[1] = JointGains::from_array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5]);
        let none = track(&plant(), &g, &r, 5.0, 1, 1);
        assert!(none.pos > 4.0 * good.pos, "{none:?} vs {good:?}");
    }
}
