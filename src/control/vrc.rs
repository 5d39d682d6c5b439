//! Variance-regularised control (VRC, thesis 3.2.3 and 3.3.4): one-step control of the arm
//! with a GP forward model from `pam fit-gp`.
//!
//! At every control step t the desired pressures `a = p_des[t]` minimise the expected
//! squared tracking error of the next joint angles (Eq. 3.19),
//!
//! `E[e^2(a)] = sum_j Q_jj ((q_des_j[t+1] - q_j[t] - mu_j(a))^2 + sigma_j^2(a))`,
//!
//! the squared error of the predicted mean (Eq. 3.17) plus `tr(Q Sigma(a))`, with `mu_j`
//! and `sigma_j^2` the posterior mean and latent variance (Eqs. 2.9, 2.10) of joint j's GP,
//! which predicts the next change of the joint angle from its inputs `[s_t, a_t]` (Eq. 3.7).
//! `Q` is diagonal (`q_weights`), so `Sigma`'s off-diagonal covariances do not enter and
//! `tr(Q Sigma) = sum_j Q_jj sigma_j^2`. Without the variance term ([`VrcOptions::variance`]
//! false) this is Eq. 3.17 minimised as in Eq. 3.18: the ablation.
//!
//! The state part of each input (`q`, `dq`, `p`, `dp` at their lags, `p_des` at lags >= 1)
//! comes from the measured history; the action part is the joint's own `p_des[t]` entries.
//! Each action is an input of one joint's model only (true of every state composition of
//! Table 3.1: joint j's model sees muscles 2j and 2j+1), so the sum splits into one
//! problem per joint over its muscles' pressures, each solved within the pressure ranges by
//! the bounded quasi-Newton method of the GP fit ([`crate::gp::lbfgsb`]) with the analytic
//! gradients of the mean and variance ([`crate::gp::Gp::predict_with_gradient`]), started
//! from the previous step's action.
//!
//! Beyond the thesis: the wanted change `q_des_j[t+1] - q_j[t]` is clipped to the range of
//! changes in joint j's training targets. A GP knows nothing of larger changes in one step
//! (after a jump of the reference, say): asking for one would drive the arm out of its
//! data at the largest pressures, where one-step control cannot brake. Within the data's
//! range the clip does nothing.
//!
//! Before the history is as long as the largest lag, the missing past is the first
//! observation (the arm at rest), with the measured pressures as the past commands.

use std::collections::VecDeque;

use crate::data::{N_JOINTS, N_MUSCLES};
use crate::gp::lbfgsb;
use crate::model::dynamics::DynamicsModel;
use crate::plant::Observation;

/// Why a model cannot drive the arm.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VrcError {
    #[error(
        "the model has joint models {0:?}; VRC needs one for each of the arm's joints 0-3 \
         (fit-gp without --joints)"
    )]
    Joints(Vec<usize>),
    #[error(
        "joint {joint}'s model needs input `{input}`, which the arm does not measure (VRC \
         supplies q, dq, p, dp and p_des of the arm's joints and muscles)"
    )]
    Unsupplied { joint: usize, input: String },
    #[error("joint {0}'s model has no action input p_des[t]: it cannot choose pressures")]
    NoAction(usize),
    #[error(
        "p_des_{muscle}[t] is an input of the models of joints {first} and {second}: VRC \
         needs each action in one joint's model"
    )]
    SharedAction {
        muscle: usize,
        first: usize,
        second: usize,
    },
    #[error("q weight of joint {0} must be finite and non-negative, got {1}")]
    Weight(usize, f64),
    #[error("pressure range of muscle {0} is empty or not finite")]
    Range(usize),
    #[error("control period must be positive and finite, got {0}")]
    Period(f64),
}

/// Settings of the controller.
#[derive(Debug, Clone, PartialEq)]
pub struct VrcOptions {
    /// Diagonal of Q (Eq. 3.16), per joint.
    pub q_weights: [f64; N_JOINTS],
    /// Include `tr(Q Sigma)` (Eq. 3.19); false is Eq. 3.17 alone.
    pub variance: bool,
    /// Iterations of the bounded solver per joint and step.
    pub max_iter: usize,
}

impl Default for VrcOptions {
    fn default() -> Self {
        VrcOptions {
            q_weights: [1.0; N_JOINTS],
            variance: true,
            max_iter: 50,
        }
    }
}

/// Where one model input comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Source {
    Q(usize),
    Dq(usize),
    P(usize),
    Dp(usize),
    /// A past command (lag >= 1) or, at lag 0, the action being chosen.
    PDes(usize),
}

/// `q_3` -> `Q(3)`; the arm's measured and commanded columns only.
fn source(column: &str) -> Option<Source> {
    let (name, index) = column.rsplit_once('_')?;
    let i: usize = index.parse().ok()?;
    let joint = |s: fn(usize) -> Source| (i < N_JOINTS).then(|| s(i));
    let muscle = |s: fn(usize) -> Source| (i < N_MUSCLES).then(|| s(i));
    match name {
        "q" => joint(Source::Q),
        "dq" => joint(Source::Dq),
        "p" => muscle(Source::P),
        "dp" => muscle(Source::Dp),
        "p_des" => muscle(Source::PDes),
        _ => None,
    }
}

/// What one control step decided and predicted.
#[derive(Debug, Clone, PartialEq)]
pub struct VrcStep {
    /// The desired pressures chosen (bar).
    pub p_des: [f64; N_MUSCLES],
    /// Predicted joint angles at t+1: `q[t] + mu_j` (rad).
    pub mean: [f64; N_JOINTS],
    /// Predicted latent variance of each joint's change (rad^2).
    pub var: [f64; N_JOINTS],
    /// Solver iterations per joint.
    pub iterations: [usize; N_JOINTS],
}

/// The controller: a model, its input wiring and the measured history.
pub struct Vrc {
    model: DynamicsModel,
    /// Per joint: each input's source and lag.
    inputs: Vec<Vec<(Source, usize)>>,
    /// Per joint: (input index, muscle) of its actions.
    actions: Vec<Vec<(usize, usize)>>,
    /// Per joint: the smallest and largest change in the training targets.
    reach: Vec<(f64, f64)>,
    opts: VrcOptions,
    lo: [f64; N_MUSCLES],
    hi: [f64; N_MUSCLES],
    dt: f64,
    /// Largest lag of any input (velocities reach one further back).
    max_lag: usize,
    /// Newest first: measured q and p at t, t-1, ...
    hist_q: VecDeque<[f64; N_JOINTS]>,
    hist_p: VecDeque<[f64; N_MUSCLES]>,
    /// Newest first: the commands of t-1, t-2, ...
    hist_cmd: VecDeque<[f64; N_MUSCLES]>,
    /// The last step's command, which becomes t-1's at the next observation.
    last: Option<[f64; N_MUSCLES]>,
}

impl Vrc {
    /// A controller for a plant with pressure ranges `range` and control period `dt`.
    pub fn new(
        model: DynamicsModel,
        range: ([f64; N_MUSCLES], [f64; N_MUSCLES]),
        dt: f64,
        opts: VrcOptions,
    ) -> Result<Vrc, VrcError> {
        let have: Vec<usize> = model.joints.iter().map(|jm| jm.joint).collect();
        if have != (0..N_JOINTS).collect::<Vec<_>>() {
            return Err(VrcError::Joints(have));
        }
        for (j, &w) in opts.q_weights.iter().enumerate() {
            if !(w.is_finite() && w >= 0.0) {
                return Err(VrcError::Weight(j, w));
            }
        }
        let (lo, hi) = range;
        for m in 0..N_MUSCLES {
            if !(lo[m].is_finite() && hi[m].is_finite() && lo[m] < hi[m]) {
                return Err(VrcError::Range(m));
            }
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(VrcError::Period(dt));
        }
        let spec = model.spec();
        let mut inputs = Vec::with_capacity(N_JOINTS);
        let mut actions = Vec::with_capacity(N_JOINTS);
        let mut owner: [Option<usize>; N_MUSCLES] = [None; N_MUSCLES];
        let mut max_lag = 0;
        for jm in &model.joints {
            let j = jm.joint;
            let mut ins = Vec::new();
            let mut acts = Vec::new();
            for (k, (column, lag)) in spec.inputs(j).into_iter().enumerate() {
                let s = source(&column).ok_or_else(|| VrcError::Unsupplied {
                    joint: j,
                    input: column.clone(),
                })?;
                let reach = if matches!(s, Source::Dq(_) | Source::Dp(_)) {
                    lag + 1
                } else {
                    lag
                };
                max_lag = max_lag.max(reach);
                if let (Source::PDes(m), 0) = (s, lag) {
                    if let Some(first) = owner[m] {
                        if first != j {
                            return Err(VrcError::SharedAction {
                                muscle: m,
                                first,
                                second: j,
                            });
                        }
                    }
                    owner[m] = Some(j);
                    acts.push((k, m));
                }
                ins.push((s, lag));
            }
            if acts.is_empty() {
                return Err(VrcError::NoAction(j));
            }
            inputs.push(ins);
            actions.push(acts);
        }
        let reach = model
            .joints
            .iter()
            .map(|jm| {
                let y = &jm.gp.y;
                let lo = y.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = y.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                (lo, hi)
            })
            .collect();
        Ok(Vrc {
            model,
            reach,
            inputs,
            actions,
            opts,
            lo,
            hi,
            dt,
            max_lag,
            hist_q: VecDeque::new(),
            hist_p: VecDeque::new(),
            hist_cmd: VecDeque::new(),
            last: None,
        })
    }

    /// The model's input `(source, lag)` from the history (lag 0 of `p_des` excluded).
    fn value(&self, s: Source, lag: usize) -> f64 {
        let q = |l: usize| self.hist_q[l.min(self.hist_q.len() - 1)];
        let p = |l: usize| self.hist_p[l.min(self.hist_p.len() - 1)];
        match s {
            Source::Q(j) => q(lag)[j],
            Source::Dq(j) => (q(lag)[j] - q(lag + 1)[j]) / self.dt,
            Source::P(m) => p(lag)[m],
            Source::Dp(m) => (p(lag)[m] - p(lag + 1)[m]) / self.dt,
            Source::PDes(m) => self.hist_cmd[(lag - 1).min(self.hist_cmd.len() - 1)][m],
        }
    }

    /// The change joint j is asked for: `change` clipped to its training targets' range.
    fn wanted(&self, j: usize, change: f64) -> f64 {
        let (lo, hi) = self.reach[j];
        change.clamp(lo, hi)
    }

    /// Joint j's raw model inputs from the history, with the actions taken from `p_des`.
    fn state_inputs(&self, j: usize, p_des: &[f64; N_MUSCLES]) -> Vec<f64> {
        self.inputs[j]
            .iter()
            .map(|&(s, lag)| match (s, lag) {
                (Source::PDes(m), 0) => p_des[m],
                _ => self.value(s, lag),
            })
            .collect()
    }

    /// Joint j's term of Eq. 3.19 (Eq. 3.17 without the variance) at the actions `u` (each
    /// in units of its muscle's range, 0 at the bottom and 1 at the top), scaled by
    /// `1 / y_std^2` of the joint's GP so that the solver's tolerances mean the same for
    /// every joint and model, with its gradient in `u` and the prediction. `r` is the
    /// wanted change `q_des[t+1] - q[t]`; `raw` holds the state inputs, its action entries
    /// are overwritten.
    fn scaled_cost(
        &self,
        j: usize,
        r: f64,
        u: &[f64],
        raw: &mut [f64],
    ) -> (f64, Vec<f64>, crate::gp::PointPrediction) {
        let jm = &self.model.joints[j];
        let gp = &jm.gp;
        let acts = &self.actions[j];
        let (lo, hi) = (&self.lo, &self.hi);
        for (i, &(k, m)) in acts.iter().enumerate() {
            raw[k] = lo[m] + u[i] * (hi[m] - lo[m]);
        }
        let x: Vec<f64> = (0..gp.d)
            .map(|k| (raw[k] - jm.x_mean[k]) / jm.x_std[k])
            .collect();
        let pp = gp.predict_with_gradient(&x);
        let e = r - pp.mean;
        let mut f = e * e;
        if self.opts.variance {
            f += pp.var;
        }
        let w = self.opts.q_weights[j] / (gp.y_std * gp.y_std);
        let g: Vec<f64> = acts
            .iter()
            .map(|&(k, m)| {
                let mut dk = -2.0 * e * pp.dmean[k];
                if self.opts.variance {
                    dk += pp.dvar[k];
                }
                w * dk * (hi[m] - lo[m]) / jm.x_std[k]
            })
            .collect();
        (w * f, g, pp)
    }

    /// Eq. 3.19's term of joint `j` (or Eq. 3.17's, without the variance) at the current
    /// history, for the reference angle `q_next` of t+1 (the wanted change clipped as in
    /// [`Vrc::step`]) and the desired pressures `p_des` (only the joint's own muscles
    /// matter), in rad^2 times the joint's weight. After a
    /// [`Vrc::step`], the history is that step's.
    pub fn cost(&self, j: usize, q_next: f64, p_des: &[f64; N_MUSCLES]) -> f64 {
        let mut raw = self.state_inputs(j, p_des);
        let u: Vec<f64> = self.actions[j]
            .iter()
            .map(|&(_, m)| (p_des[m] - self.lo[m]) / (self.hi[m] - self.lo[m]))
            .collect();
        let r = self.wanted(j, q_next - self.hist_q[0][j]);
        let gp = &self.model.joints[j].gp;
        self.scaled_cost(j, r, &u, &mut raw).0 * gp.y_std * gp.y_std
    }

    /// The command the plant applied at this step (after its own clipping), which becomes
    /// `p_des[t-1]` at the next one; without it, the step's own choice does.
    pub fn applied(&mut self, p_des: &[f64; N_MUSCLES]) {
        self.last = Some(*p_des);
    }

    /// Joint j's prediction at the current history for the pressures `p_des`: the angle at
    /// t+1 (rad) and the latent variance of its change (rad^2).
    pub fn predict(&self, j: usize, p_des: &[f64; N_MUSCLES]) -> (f64, f64) {
        let mut raw = self.state_inputs(j, p_des);
        let u: Vec<f64> = self.actions[j]
            .iter()
            .map(|&(_, m)| (p_des[m] - self.lo[m]) / (self.hi[m] - self.lo[m]))
            .collect();
        let (_, _, pp) = self.scaled_cost(j, 0.0, &u, &mut raw);
        (self.hist_q[0][j] + pp.mean, pp.var)
    }

    /// Decide the desired pressures at the observation `obs`, for the reference angles
    /// `q_next` one control period later.
    pub fn step(&mut self, obs: &Observation, q_next: &[f64; N_JOINTS]) -> VrcStep {
        if self.hist_q.is_empty() {
            // The missing past: the arm at rest at its first observation, commanded to the
            // pressures it measures.
            let at_rest: [f64; N_MUSCLES] =
                std::array::from_fn(|m| obs.p[m].clamp(self.lo[m], self.hi[m]));
            for _ in 0..=self.max_lag {
                self.hist_q.push_back(obs.q);
                self.hist_p.push_back(obs.p);
                self.hist_cmd.push_back(at_rest);
            }
        } else {
            self.hist_q.push_front(obs.q);
            self.hist_p.push_front(obs.p);
            self.hist_q.truncate(self.max_lag + 1);
            self.hist_p.truncate(self.max_lag + 1);
            if let Some(c) = self.last.take() {
                self.hist_cmd.push_front(c);
                self.hist_cmd.truncate(self.max_lag.max(1));
            }
        }
        let warm = self.hist_cmd[0];
        let mut out = VrcStep {
            p_des: warm,
            mean: [0.0; N_JOINTS],
            var: [0.0; N_JOINTS],
            iterations: [0; N_JOINTS],
        };
        for j in 0..N_JOINTS {
            let acts = &self.actions[j];
            let (lo, hi) = (&self.lo, &self.hi);
            let r = self.wanted(j, q_next[j] - obs.q[j]);
            let mut raw = self.state_inputs(j, &warm);
            let u0: Vec<f64> = acts
                .iter()
                .map(|&(_, m)| (warm[m] - lo[m]) / (hi[m] - lo[m]))
                .collect();
            let (ulo, uhi) = (vec![0.0; acts.len()], vec![1.0; acts.len()]);
            let opts = lbfgsb::Options {
                max_iter: self.opts.max_iter,
                max_evals: 4 * self.opts.max_iter,
                ..Default::default()
            };
            let mut scratch = raw.clone();
            let res = lbfgsb::minimize(
                |u| {
                    let (f, g, _) = self.scaled_cost(j, r, u, &mut scratch);
                    (f, g)
                },
                &u0,
                &ulo,
                &uhi,
                &opts,
            );
            let (_, _, pp) = self.scaled_cost(j, r, &res.x, &mut raw);
            for (i, &(_, m)) in acts.iter().enumerate() {
                out.p_des[m] = lo[m] + res.x[i] * (hi[m] - lo[m]);
            }
            out.mean[j] = obs.q[j] + pp.mean;
            out.var[j] = pp.var;
            out.iterations[j] = res.iterations;
        }
        self.last = Some(out.p_des);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{record_tracking, Reference};
    use crate::data::features::FeatureSpec;
    use crate::data::subsample::Selection;
    use crate::gp::FitOptions;
    use crate::model::dynamics::FitSpec;
    use crate::plant::{Plant, PlantConfig, SimArm};

    /// A small s4 model of the ideal arm from 20 s of PID tracking of a sine.
    fn model(features: &str, joints: Vec<usize>) -> (DynamicsModel, PlantConfig) {
        let cfg = PlantConfig::preset("ideal").unwrap();
        let table = record_tracking(&cfg, "sine0.1", 2000, 2);
        let spec = FitSpec {
            features: FeatureSpec::parse(features).unwrap(),
            target_suffix: String::new(),
            joints,
            selection: Selection::Kmeans,
            points: 80,
            seed: 1,
            gp: FitOptions::default(),
        };
        (DynamicsModel::fit(&table, &spec).unwrap(), cfg)
    }

    #[test]
    fn the_cost_gradient_matches_finite_differences() {
        let (m, cfg) = model("s4", vec![0, 1, 2, 3]);
        let arm = SimArm::new(&cfg, 3);
        for variance in [true, false] {
            let opts = VrcOptions {
                variance,
                q_weights: [1.0, 2.0, 0.5, 1.0],
                ..Default::default()
            };
            let mut vrc = Vrc::new(m.clone(), arm.pressure_range(), 0.01, opts).unwrap();
            let obs = arm.observe().clone();
            // Wanted changes of the size of one step's motion in the data.
            let q_next = std::array::from_fn(|j| obs.q[j] + 2e-4 * (j as f64 - 1.5));
            vrc.step(&obs, &q_next);
            for j in 0..N_JOINTS {
                let r = q_next[j] - obs.q[j];
                let mut raw = vrc.state_inputs(j, &[0.0; N_MUSCLES]);
                for u in [[0.3, 0.6], [0.8, 0.1], [0.5, 0.5]] {
                    let (f, g, _) = vrc.scaled_cost(j, r, &u, &mut raw);
                    for i in 0..2 {
                        // Fourth-order central differences with a step large against the
                        // rounding noise of the variance (sf2 - k^T K^-1 k cancels: about
                        // 1e-9 here) and small against the lengthscales.
                        let h = 5e-3;
                        let at = |t: f64, raw: &mut Vec<f64>| {
                            let mut a = u;
                            a[i] += t;
                            vrc.scaled_cost(j, r, &a, raw).0
                        };
                        let fd = (8.0 * (at(h, &mut raw) - at(-h, &mut raw))
                            - (at(2.0 * h, &mut raw) - at(-2.0 * h, &mut raw)))
                            / (12.0 * h);
                        let tol = 1e-4 * fd.abs() + 1e-8 * (1.0 + f.abs()) / h;
                        assert!(
                            (g[i] - fd).abs() <= tol,
                            "joint {j} u {u:?} input {i}: {} against {fd}",
                            g[i]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn the_chosen_pressures_minimise_eq_3_19_over_a_grid() {
        let (m, cfg) = model("s4", vec![0, 1, 2, 3]);
        let mut arm = SimArm::new(&cfg, 4);
        let mut vrc = Vrc::new(
            m,
            arm.pressure_range(),
            arm.control_period(),
            VrcOptions::default(),
        )
        .unwrap();
        let reference = Reference::named("sine0.1").unwrap();
        let (lo, hi) = arm.pressure_range();
        for k in 0..60 {
            let obs = arm.observe().clone();
            let q_next = reference.at(obs.t + 0.01).q;
            let out = vrc.step(&obs, &q_next);
            if k % 20 == 19 {
                for j in 0..N_JOINTS {
                    let chosen = vrc.cost(j, q_next[j], &out.p_des);
                    // Brute force over the joint's pair on a 41 x 41 grid.
                    let mut best = f64::INFINITY;
                    let mut p = out.p_des;
                    for a in 0..=40 {
                        for b in 0..=40 {
                            let (ma, mb) = (2 * j, 2 * j + 1);
                            p[ma] = lo[ma] + (hi[ma] - lo[ma]) * a as f64 / 40.0;
                            p[mb] = lo[mb] + (hi[mb] - lo[mb]) * b as f64 / 40.0;
                            best = best.min(vrc.cost(j, q_next[j], &p));
                        }
                    }
                    assert!(
                        chosen <= best * (1.0 + 1e-3) + 1e-12,
                        "step {k} joint {j}: VRC's cost {chosen:e} above the grid's {best:e}"
                    );
                }
            }
            arm.step(&out.p_des);
        }
    }

    /// Fed a recording step by step, with the recorded commands as the applied ones, the
    /// controller's inputs are the design matrix's: its predictions are the model's
    /// one-step predictions on the table.
    #[test]
    fn the_inputs_from_the_history_are_the_design_matrix() {
        for features in ["s4", "s5", "q[t..t-3], dq[t-1], p[t..t-1], p_des[t-1..t-2]"] {
            let (m, cfg) = model(features, vec![0, 1, 2, 3]);
            let arm = SimArm::new(&cfg, 6);
            let table = record_tracking(&cfg, "triangle", 300, 6);
            let rows = crate::model::dynamics::one_step_rows(&m, &table).unwrap();
            let mut vrc = Vrc::new(m, arm.pressure_range(), 0.01, VrcOptions::default()).unwrap();
            let col = |n: String| table.f64(&n).unwrap().to_vec();
            let q: Vec<Vec<f64>> = (0..N_JOINTS).map(|j| col(format!("q_{j}"))).collect();
            let p: Vec<Vec<f64>> = (0..N_MUSCLES).map(|i| col(format!("p_{i}"))).collect();
            let pd: Vec<Vec<f64>> = (0..N_MUSCLES).map(|i| col(format!("p_des_{i}"))).collect();
            let mut checked = 0;
            for t in 0..table.nrows() - 1 {
                let obs = Observation {
                    t: t as f64 * 0.01,
                    q: std::array::from_fn(|j| q[j][t]),
                    p: std::array::from_fn(|i| p[i][t]),
                };
                vrc.step(&obs, &obs.q);
                let cmd: [f64; N_MUSCLES] = std::array::from_fn(|i| pd[i][t]);
                vrc.applied(&cmd);
                for (j, rows_j, mean, var) in &rows {
                    if let Ok(k) = rows_j.binary_search(&t) {
                        let (qn, v) = vrc.predict(*j, &cmd);
                        assert!(
                            (qn - (q[*j][t] + mean[k])).abs() < 1e-9 && (v - var[k]).abs() < 1e-12,
                            "{features}: joint {j} row {t}: {qn} {v} against {} {}",
                            q[*j][t] + mean[k],
                            var[k]
                        );
                        checked += 1;
                    }
                }
            }
            assert!(checked > 1000, "{features}: {checked}");
        }
    }

    #[test]
    fn models_the_arm_cannot_feed_are_refused() {
        let cfg = PlantConfig::preset("ideal").unwrap();
        let arm = SimArm::new(&cfg, 1);
        let (part, _) = model("s1", vec![1]);
        let e = Vrc::new(part, arm.pressure_range(), 0.01, VrcOptions::default());
        assert!(matches!(e, Err(VrcError::Joints(ref j)) if j == &[1]));
        let (m, _) = model("s1", vec![0, 1, 2, 3]);
        let bad = VrcOptions {
            q_weights: [1.0, f64::NAN, 1.0, 1.0],
            ..Default::default()
        };
        let e = Vrc::new(m.clone(), arm.pressure_range(), 0.01, bad);
        assert!(matches!(e, Err(VrcError::Weight(1, _))));
        let e = Vrc::new(m, arm.pressure_range(), 0.0, VrcOptions::default());
        assert!(matches!(e, Err(VrcError::Period(_))));
        assert_eq!(source("t"), None);
        assert_eq!(source("q_4"), None);
        assert_eq!(source("temp_1"), None);
        assert_eq!(source("p_des_7"), Some(Source::PDes(7)));
    }
}
