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
//! gradients of the mean and variance in the action inputs only
//! ([`crate::gp::Gp::predict_with_gradient_in`]: one pass over the Cholesky factor), started
//! from the previous step's action and the previous solve's curvature pairs
//! ([`crate::gp::lbfgsb::minimize_with_memory`]), and stopped at a resolution of 1e-5 of
//! each pressure range (`ACTION_TOL`). Together these keep a step of four joints with a
//! 300-point model within 1 ms at the 99th percentile (`cargo bench --bench speed -- vrc`).
//!
//! Beyond the thesis: the wanted change `q_des_j[t+1] - q_j[t]` is clipped to the range of
//! changes in joint j's training targets. A GP knows nothing of larger changes in one step
//! (after a jump of the reference, say): asking for one would drive the arm out of its
//! data at the largest pressures, where one-step control cannot brake. Within the data's
//! range the clip does nothing.
//!
//! Also beyond the thesis (its "multi-step" future work), a horizon of H steps
//! ([`VrcOptions::horizon`], 1 by default): the action is held for H steps, the GP is rolled
//! out (each predicted angle becomes an input of the next prediction), and the joint's muscle
//! pressures follow the held command by a first-order lag `p[t+1] = p[t] + c (a - p[t])`
//! capped at the largest measured step, `c` fitted to the measured history by least
//! squares ([`Vrc::pressure_gain`]). The cost sums Eq. 3.19's terms of t+1..t+H, each step's
//! variance being the sum of the one-step variances up to it (the uncertainty of the
//! rolled-out inputs is not propagated), and the wanted change of t+k is clipped to k times
//! the training range. Its gradient is carried forward through the rollout. One-step
//! control cannot see that a command acts mostly after the next step (the pressure lag of
//! 40-52 ms is four to five control periods), which the horizon can.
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
    #[error("horizon must be 1 to 50 steps, got {0}")]
    Horizon(usize),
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
    /// Steps ahead the cost looks (1: the thesis's one-step control). With `H > 1` the
    /// action is held for H steps and the model is rolled out: each predicted angle feeds
    /// the next prediction, and the joint's muscle pressures follow the held command by a
    /// first-order lag estimated from the measured history ([`Vrc::pressure_gain`]). The
    /// cost sums Eq. 3.19's terms of t+1..t+H, the variance of t+k being the sum of the
    /// one-step variances up to it (the inputs' uncertainty is not propagated).
    pub horizon: usize,
}

impl Default for VrcOptions {
    fn default() -> Self {
        VrcOptions {
            q_weights: [1.0; N_JOINTS],
            variance: true,
            max_iter: 50,
            horizon: 1,
        }
    }
}

/// The prior of the per-step pressure gain `c` in `p[t+1] = p[t] + c (p_des[t] - p[t])`: a
/// 40 ms first-order lag at 100 Hz (`1 - exp(-10/40)`), and its weight in bar^2 of
/// command steps (a few steps of data outweigh it).
const PRESSURE_GAIN_PRIOR: f64 = 0.221;
const PRESSURE_GAIN_PRIOR_WEIGHT: f64 = 0.01;

/// The resolution of the solve, in units of each muscle's pressure range: 1e-5 of a 3 bar
/// range is 30 microbar, far below what a proportional valve resolves. Without it, the
/// solver backtracks to the last bit where the cost's rounding noise (a variance computed
/// as a small difference of the signal variance and `k^T K^-1 k`) hides the decrease.
const ACTION_TOL: f64 = 1e-5;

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
    /// Cost evaluations per joint (each one GP prediction per horizon step).
    pub evaluations: [usize; N_JOINTS],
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
    /// Per muscle, the sums of the least-squares pressure gain (prior included):
    /// `sum (p_des[t-1] - p[t-1]) (p[t] - p[t-1])` and `sum (p_des[t-1] - p[t-1])^2`.
    gain_sums: [(f64, f64); N_MUSCLES],
    /// Per muscle, the largest pressure change in one step seen so far (bar): the valve's
    /// flow limit, which caps the rollout's pressure steps.
    max_step: [f64; N_MUSCLES],
    /// Per joint, the curvature pairs of its last solve, which start the next one (the
    /// cost changes little from one step to the next).
    memory: Vec<lbfgsb::Memory>,
}

/// A value in the rolled-out history and its derivatives in the joint's actions `u`.
#[derive(Clone, Debug)]
struct Dual {
    v: f64,
    d: Vec<f64>,
}

impl Dual {
    fn constant(v: f64, n: usize) -> Dual {
        Dual { v, d: vec![0.0; n] }
    }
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
        if !(1..=50).contains(&opts.horizon) {
            return Err(VrcError::Horizon(opts.horizon));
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
            max_step: [f64::INFINITY; N_MUSCLES],
            gain_sums: [(
                PRESSURE_GAIN_PRIOR * PRESSURE_GAIN_PRIOR_WEIGHT,
                PRESSURE_GAIN_PRIOR_WEIGHT,
            ); N_MUSCLES],
            memory: vec![lbfgsb::Memory::new(); N_JOINTS],
        })
    }

    /// Steps ahead the cost looks ([`VrcOptions::horizon`]).
    pub fn horizon(&self) -> usize {
        self.opts.horizon
    }

    /// Muscle m's pressure gain per step, `c` in `p[t+1] = p[t] + c (p_des[t] - p[t])`:
    /// least squares over the measured history with the prior [`PRESSURE_GAIN_PRIOR`],
    /// clipped to [0, 1] (a first-order lag neither reverses nor overshoots).
    pub fn pressure_gain(&self, m: usize) -> f64 {
        let (sxy, sxx) = self.gain_sums[m];
        (sxy / sxx).clamp(0.0, 1.0)
    }

    /// Muscle m's largest pressure change in one step measured so far (bar; infinite before
    /// the second observation): the rollout's pressure steps are capped at it, as the
    /// valve's flow caps the plant's.
    pub fn pressure_max_step(&self, m: usize) -> f64 {
        self.max_step[m]
    }

    /// Input `(s, lag)` of joint j's model at rollout step k (the prediction of t+k+1 from
    /// t+k) as a value with derivatives in the actions: times up to t come from the
    /// measured history, later ones from the rollout (`qf[i]`, `pf[i]` are joint j's angle
    /// and its muscles' pressures at t+i+1); commands from t on are the held actions `a`.
    /// Other joints' angles and other muscles' pressures and commands are held at their
    /// latest values.
    #[allow(clippy::too_many_arguments)]
    fn rollout_input(
        &self,
        j: usize,
        (s, lag): (Source, usize),
        k: usize,
        qf: &[Dual],
        pf: &[Vec<Dual>],
        a: &[Dual],
    ) -> Dual {
        let n = a.len();
        let acts = &self.actions[j];
        // Time t + k - lag relative to t.
        let at = |lag: usize| k as isize - lag as isize;
        let q = |jj: usize, lag: usize| -> Dual {
            let tau = at(lag);
            if tau <= 0 {
                let l = (-tau) as usize;
                Dual::constant(self.hist_q[l.min(self.hist_q.len() - 1)][jj], n)
            } else if jj == j {
                qf[tau as usize - 1].clone()
            } else {
                Dual::constant(self.hist_q[0][jj], n)
            }
        };
        let own = |m: usize| acts.iter().position(|&(_, mm)| mm == m);
        let p = |m: usize, lag: usize| -> Dual {
            let tau = at(lag);
            if tau <= 0 {
                let l = (-tau) as usize;
                Dual::constant(self.hist_p[l.min(self.hist_p.len() - 1)][m], n)
            } else if let Some(i) = own(m) {
                pf[i][tau as usize - 1].clone()
            } else {
                Dual::constant(self.hist_p[0][m], n)
            }
        };
        let diff = |x: Dual, y: Dual| Dual {
            v: (x.v - y.v) / self.dt,
            d: x.d
                .iter()
                .zip(&y.d)
                .map(|(a, b)| (a - b) / self.dt)
                .collect(),
        };
        match s {
            Source::Q(jj) => q(jj, lag),
            Source::Dq(jj) => diff(q(jj, lag), q(jj, lag + 1)),
            Source::P(m) => p(m, lag),
            Source::Dp(m) => diff(p(m, lag), p(m, lag + 1)),
            Source::PDes(m) => {
                let tau = at(lag);
                match own(m) {
                    Some(i) if tau >= 0 => a[i].clone(),
                    _ if tau < 0 => {
                        let l = (-tau - 1) as usize;
                        Dual::constant(self.hist_cmd[l.min(self.hist_cmd.len() - 1)][m], n)
                    }
                    _ => Dual::constant(self.hist_cmd[0][m], n),
                }
            }
        }
    }

    /// Joint j's cost at the actions `u` (each in units of its muscle's range, 0 at the
    /// bottom and 1 at the top), held for the horizon: the sum over k = 1..H of Eq. 3.19's
    /// term `(r_k - (q[t+k] - q[t]))^2 + var(q[t+k])` (Eq. 3.17's without the variance),
    /// weighted by the joint's q weight and scaled by `1 / y_std^2` of its GP so that the
    /// solver's tolerances mean the same for every joint and model; with its gradient in
    /// `u` (forward-mode through the rollout, the GP's input gradients of Eqs. 2.9 and
    /// 2.10) and the one-step prediction. `r[k-1]` is the wanted change `q_des[t+k] -
    /// q[t]`. With H = 1 this is the thesis's Eq. 3.19 for joint j.
    fn scaled_cost(
        &self,
        j: usize,
        r: &[f64],
        u: &[f64],
    ) -> (f64, Vec<f64>, crate::gp::PointPrediction) {
        let jm = &self.model.joints[j];
        let gp = &jm.gp;
        let acts = &self.actions[j];
        let n = acts.len();
        let (lo, hi) = (&self.lo, &self.hi);
        let a: Vec<Dual> = acts
            .iter()
            .enumerate()
            .map(|(i, &(_, m))| {
                let mut d = vec![0.0; n];
                d[i] = hi[m] - lo[m];
                Dual {
                    v: lo[m] + u[i] * (hi[m] - lo[m]),
                    d,
                }
            })
            .collect();
        let horizon = r.len();
        let q0 = self.hist_q[0][j];
        let mut qf: Vec<Dual> = Vec::with_capacity(horizon);
        let mut pf: Vec<Vec<Dual>> = vec![Vec::with_capacity(horizon); n];
        let (mut f, mut g) = (0.0, vec![0.0; n]);
        // The accumulated variance and its gradient.
        let (mut var, mut dvar) = (0.0, vec![0.0; n]);
        let mut first = None;
        let mut change = Dual::constant(0.0, n);
        for k in 0..horizon {
            let x: Vec<Dual> = self.inputs[j]
                .iter()
                .map(|&si| self.rollout_input(j, si, k, &qf, &pf, &a))
                .collect();
            let xs: Vec<f64> = (0..gp.d)
                .map(|i| (x[i].v - jm.x_mean[i]) / jm.x_std[i])
                .collect();
            // Only the inputs the actions move need a gradient: at the first step the
            // actions themselves, later also what the rollout has predicted.
            let moved: Vec<usize> = (0..gp.d)
                .filter(|&i| x[i].d.iter().any(|&v| v != 0.0))
                .collect();
            let pp = gp.predict_with_gradient_in(&xs, &moved);
            // Chain rule: d/du = sum_i (d/dx_i) (dx_i/du) / x_std_i.
            let chain = |grad: &[f64]| -> Vec<f64> {
                (0..n)
                    .map(|c| {
                        moved
                            .iter()
                            .zip(grad)
                            .map(|(&i, g)| g / jm.x_std[i] * x[i].d[c])
                            .sum::<f64>()
                    })
                    .collect()
            };
            let (dmu, dv) = (chain(&pp.dmean), chain(&pp.dvar));
            // The change q[t+k+1] - q[t] as a sum of predicted steps (not a difference of
            // angles, which would lose the small steps' low bits).
            change = Dual {
                v: change.v + pp.mean,
                d: change.d.iter().zip(&dmu).map(|(a, b)| a + b).collect(),
            };
            let e = r[k] - change.v;
            f += e * e;
            for c in 0..n {
                g[c] += -2.0 * e * change.d[c];
            }
            let next = Dual {
                v: q0 + change.v,
                d: change.d.clone(),
            };
            if self.opts.variance {
                var += pp.var;
                for c in 0..n {
                    dvar[c] += dv[c];
                }
                f += var;
                for c in 0..n {
                    g[c] += dvar[c];
                }
            }
            qf.push(next);
            if k + 1 < horizon {
                // The pressure lag: p[t+k+1] = p[t+k] + c (a - p[t+k]), the step capped at
                // the largest measured one (where capped, the command has no effect).
                for (i, &(_, m)) in acts.iter().enumerate() {
                    let c = self.pressure_gain(m);
                    let cap = self.max_step[m];
                    let pk = if k == 0 {
                        Dual::constant(self.hist_p[0][m], n)
                    } else {
                        pf[i][k - 1].clone()
                    };
                    let step = c * (a[i].v - pk.v);
                    let next = if step.abs() <= cap {
                        Dual {
                            v: pk.v + step,
                            d: (0..n)
                                .map(|cc| (1.0 - c) * pk.d[cc] + c * a[i].d[cc])
                                .collect(),
                        }
                    } else {
                        Dual {
                            v: pk.v + cap.copysign(step),
                            d: pk.d.clone(),
                        }
                    };
                    pf[i].push(next);
                }
            }
            if k == 0 {
                first = Some(pp);
            }
        }
        let w = self.opts.q_weights[j] / (gp.y_std * gp.y_std);
        (
            w * f,
            g.into_iter().map(|v| w * v).collect(),
            first.expect("a horizon of at least one step"),
        )
    }

    /// The wanted changes `q_des[t+k] - q[t]`, k = 1..H, each clipped to k times the range
    /// of joint j's training targets; `refs` beyond its end repeat its last entry.
    fn wanted_ahead(&self, j: usize, refs: &[[f64; N_JOINTS]]) -> Vec<f64> {
        let (lo, hi) = self.reach[j];
        let q0 = self.hist_q[0][j];
        (1..=self.opts.horizon)
            .map(|k| {
                let target = refs[(k - 1).min(refs.len() - 1)][j];
                (target - q0).clamp(k as f64 * lo, k as f64 * hi)
            })
            .collect()
    }

    /// Eq. 3.19's term of joint `j` (or Eq. 3.17's, without the variance) at the current
    /// history, for the reference angle `q_next` of t+1 (the wanted change clipped as in
    /// [`Vrc::step`]) and the desired pressures `p_des` (only the joint's own muscles
    /// matter), in rad^2 times the joint's weight. After a
    /// [`Vrc::step`], the history is that step's.
    pub fn cost(&self, j: usize, q_next: f64, p_des: &[f64; N_MUSCLES]) -> f64 {
        let mut refs = [self.hist_q[0]];
        refs[0][j] = q_next;
        self.cost_ahead(j, &refs, p_des)
    }

    /// [`Vrc::cost`] over the horizon, for the reference angles `refs[k-1]` of t+k (as in
    /// [`Vrc::step_ahead`]).
    pub fn cost_ahead(&self, j: usize, refs: &[[f64; N_JOINTS]], p_des: &[f64; N_MUSCLES]) -> f64 {
        let u: Vec<f64> = self.actions[j]
            .iter()
            .map(|&(_, m)| (p_des[m] - self.lo[m]) / (self.hi[m] - self.lo[m]))
            .collect();
        let r = self.wanted_ahead(j, refs);
        let gp = &self.model.joints[j].gp;
        self.scaled_cost(j, &r, &u).0 * gp.y_std * gp.y_std
    }

    /// The command the plant applied at this step (after its own clipping), which becomes
    /// `p_des[t-1]` at the next one; without it, the step's own choice does.
    pub fn applied(&mut self, p_des: &[f64; N_MUSCLES]) {
        self.last = Some(*p_des);
    }

    /// Joint j's prediction at the current history for the pressures `p_des`: the angle at
    /// t+1 (rad) and the latent variance of its change (rad^2).
    pub fn predict(&self, j: usize, p_des: &[f64; N_MUSCLES]) -> (f64, f64) {
        let u: Vec<f64> = self.actions[j]
            .iter()
            .map(|&(_, m)| (p_des[m] - self.lo[m]) / (self.hi[m] - self.lo[m]))
            .collect();
        let (_, _, pp) = self.scaled_cost(j, &[0.0], &u);
        (self.hist_q[0][j] + pp.mean, pp.var)
    }

    /// Decide the desired pressures at the observation `obs`, for the reference angles
    /// `q_next` one control period later (a horizon of one step; with a longer one the
    /// reference is held beyond t+1: use [`Vrc::step_ahead`]).
    pub fn step(&mut self, obs: &Observation, q_next: &[f64; N_JOINTS]) -> VrcStep {
        self.step_ahead(obs, std::slice::from_ref(q_next))
    }

    /// Decide the desired pressures at the observation `obs`, for the reference angles
    /// `refs[k-1]` of t+k, k = 1..H (at least one; missing ones repeat the last).
    pub fn step_ahead(&mut self, obs: &Observation, refs: &[[f64; N_JOINTS]]) -> VrcStep {
        assert!(!refs.is_empty(), "step_ahead: no reference");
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
            self.hist_q.truncate(self.max_lag.max(1) + 1);
            self.hist_p.truncate(self.max_lag.max(1) + 1);
            if let Some(c) = self.last.take() {
                self.hist_cmd.push_front(c);
                self.hist_cmd.truncate(self.max_lag.max(1));
                // The pressure lag's least squares: how far p moved towards the command.
                for m in 0..N_MUSCLES {
                    let step = c[m] - self.hist_p[1][m];
                    let moved = self.hist_p[0][m] - self.hist_p[1][m];
                    if step.is_finite() && moved.is_finite() {
                        self.gain_sums[m].0 += step * moved;
                        self.gain_sums[m].1 += step * step;
                        self.max_step[m] = if self.max_step[m].is_finite() {
                            self.max_step[m].max(moved.abs())
                        } else {
                            moved.abs()
                        };
                    }
                }
            }
        }
        let warm = self.hist_cmd[0];
        let mut out = VrcStep {
            p_des: warm,
            mean: [0.0; N_JOINTS],
            var: [0.0; N_JOINTS],
            iterations: [0; N_JOINTS],
            evaluations: [0; N_JOINTS],
        };
        for j in 0..N_JOINTS {
            let acts = &self.actions[j];
            let (lo, hi) = (&self.lo, &self.hi);
            let r = self.wanted_ahead(j, refs);
            let u0: Vec<f64> = acts
                .iter()
                .map(|&(_, m)| (warm[m] - lo[m]) / (hi[m] - lo[m]))
                .collect();
            let (ulo, uhi) = (vec![0.0; acts.len()], vec![1.0; acts.len()]);
            let opts = lbfgsb::Options {
                max_iter: self.opts.max_iter,
                max_evals: 4 * self.opts.max_iter,
                xtol: ACTION_TOL,
                ..Default::default()
            };
            // The prediction at the lowest cost evaluated, which is where the solver ends:
            // kept so that the result needs no extra evaluation.
            let mut best: Option<(f64, Vec<f64>, crate::gp::PointPrediction)> = None;
            let mut memory = std::mem::take(&mut self.memory[j]);
            let res = lbfgsb::minimize_with_memory(
                |u| {
                    let (f, g, pp) = self.scaled_cost(j, &r, u);
                    if best.as_ref().is_none_or(|(bf, _, _)| f < *bf) {
                        best = Some((f, u.to_vec(), pp));
                    }
                    (f, g)
                },
                &u0,
                &ulo,
                &uhi,
                &opts,
                &mut memory,
            );
            self.memory[j] = memory;
            let pp = match best {
                Some((_, x, pp)) if x == res.x => pp,
                _ => self.scaled_cost(j, &r, &res.x).2,
            };
            for (i, &(_, m)) in acts.iter().enumerate() {
                out.p_des[m] = lo[m] + res.x[i] * (hi[m] - lo[m]);
            }
            out.mean[j] = obs.q[j] + pp.mean;
            out.var[j] = pp.var;
            out.iterations[j] = res.iterations;
            out.evaluations[j] = res.evaluations;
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
        let reference = Reference::named("sine0.1").unwrap();
        for (variance, horizon) in [(true, 1), (false, 1), (true, 4), (false, 4)] {
            let opts = VrcOptions {
                variance,
                horizon,
                q_weights: [1.0, 2.0, 0.5, 1.0],
                ..Default::default()
            };
            let mut arm = SimArm::new(&cfg, 3);
            let mut vrc = Vrc::new(m.clone(), arm.pressure_range(), 0.01, opts).unwrap();
            // A history in motion, and pressure gains estimated from it.
            for _ in 0..30 {
                let obs = arm.observe().clone();
                let refs: Vec<[f64; N_JOINTS]> = (1..=horizon)
                    .map(|k| reference.at(obs.t + 0.01 * k as f64).q)
                    .collect();
                let out = vrc.step_ahead(&obs, &refs);
                vrc.applied(&arm.step(&out.p_des));
            }
            let obs = arm.observe().clone();
            vrc.step_ahead(&obs, &[obs.q]);
            // The rollout's pressure steps are capped at the largest measured step, a kink
            // that central differences would straddle: lifted here (the capped branch, whose
            // derivative in the command is 0, is a copy of the held pressure's).
            vrc.max_step = [f64::INFINITY; N_MUSCLES];
            for j in 0..N_JOINTS {
                // Wanted changes of the size of a few steps' motion in the data.
                let r: Vec<f64> = (1..=horizon)
                    .map(|k| 2e-4 * k as f64 * (j as f64 - 1.5))
                    .collect();
                for u in [[0.3, 0.6], [0.8, 0.1], [0.5, 0.5]] {
                    let (f, g, _) = vrc.scaled_cost(j, &r, &u);
                    for i in 0..2 {
                        // Fourth-order central differences with a step large against the
                        // rounding noise of the variance (sf2 - k^T K^-1 k cancels: about
                        // 1e-9 here) and small against the lengthscales.
                        let h = 5e-3;
                        let at = |t: f64| {
                            let mut a = u;
                            a[i] += t;
                            vrc.scaled_cost(j, &r, &a).0
                        };
                        let fd =
                            (8.0 * (at(h) - at(-h)) - (at(2.0 * h) - at(-2.0 * h))) / (12.0 * h);
                        let tol = 1e-4 * fd.abs() + 1e-8 * horizon as f64 * (1.0 + f.abs()) / h;
                        assert!(
                            (g[i] - fd).abs() <= tol,
                            "horizon {horizon} joint {j} u {u:?} input {i}: {} against {fd}",
                            g[i]
                        );
                    }
                }
            }
        }
    }

    /// The rollout's pressure lag, estimated from the history, is the plant's first-order
    /// lag: `1 - exp(-dt / tau)` per step for the ideal arm's time constants (52 ms for the
    /// 1 m muscles of joint 0, 40 ms for the others), whatever the prior, under commands
    /// slow enough for the valve's flow limit (30 bar/s) not to act; the largest step is
    /// the largest measured one.
    #[test]
    fn the_pressure_gain_is_the_plants_first_order_lag() {
        let (m, cfg) = model("s4", vec![0, 1, 2, 3]);
        let mut arm = SimArm::new(&cfg, 5);
        let opts = VrcOptions {
            horizon: 3,
            ..Default::default()
        };
        let mut vrc = Vrc::new(m, arm.pressure_range(), 0.01, opts).unwrap();
        for m in 0..N_MUSCLES {
            assert_eq!(vrc.pressure_gain(m), PRESSURE_GAIN_PRIOR);
            assert_eq!(vrc.pressure_max_step(m), f64::INFINITY);
        }
        let mut largest = [0.0f64; N_MUSCLES];
        let mut last_p = arm.observe().p;
        for k in 0..300 {
            let obs = arm.observe().clone();
            for m in 0..N_MUSCLES {
                largest[m] = largest[m].max((obs.p[m] - last_p[m]).abs());
            }
            last_p = obs.p;
            vrc.step_ahead(&obs, &[obs.q]);
            // The commands are the test's own: slow antagonistic sines (under 1 bar/s).
            let t = 0.01 * k as f64;
            let cmd: [f64; N_MUSCLES] = std::array::from_fn(|m| {
                let s = if m % 2 == 0 { 1.0 } else { -1.0 };
                1.65 + s * 0.3 * (std::f64::consts::TAU * 0.5 * t + m as f64).sin()
            });
            vrc.applied(&arm.step(&cmd));
        }
        for m in 0..N_MUSCLES {
            let tau: f64 = if m < 2 { 0.052 } else { 0.040 };
            let want = 1.0 - (-0.01 / tau).exp();
            let got = vrc.pressure_gain(m);
            assert!(
                (got - want).abs() <= 0.05 * want,
                "muscle {m}: gain {got} against {want} of a {tau} s lag"
            );
            assert_eq!(vrc.pressure_max_step(m), largest[m], "muscle {m}");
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
