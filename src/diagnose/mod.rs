//! The diagnosis loop: compare a model with measurements, show where it fails, name the
//! physical effect that is missing, add it and watch the error fall.
//!
//! 1. **Residuals.** A physics model (`physics`) is rolled out anchored to the measurement:
//!    every row (one step), every `horizon` rows, and free. Its *signature residual* is the
//!    one-step error of the joint velocity, `dq_f[t+1] - dq^[t+1]`: the missing torque of one
//!    control step, which the angle error only shows twice integrated. A GP model (`dynamics`)
//!    gives its one-step error of the angle change.
//! 2. **Where it fails.** The horizon angle error by regimes a roboticist thinks in (speed,
//!    direction, rising or falling pressure difference, near-zero velocity, angle,
//!    co-contraction, elapsed time, cumulative pneumatic work, excitation segment), and the
//!    worst one-second windows.
//! 3. **Which effect is missing.** Each candidate effect of the plant that the model lacks is
//!    switched on in the reference physics at its default strength (and at a variant), and the
//!    change of the one-step velocity prediction it causes is its *signature feature* at the
//!    measured states: the direction in which that effect would move the prediction. Evidence
//!    = held-out fraction of the signature residual's variance explained by that family
//!    (least squares per joint, two-fold cross-fitting over alternating one-second blocks),
//!    judged against a circular-shift null (the features shifted in time by at least two
//!    blocks against the residual, which keeps both autocorrelations). `missing-state` is the
//!    residual's own predictability from its past beyond what the significant effects
//!    explain; `quantization` is the encoder noise floor, reported, never "added".
//! 4. **Ladder** (`ladder`): add the strongest significant effect, recalibrate on training
//!    data, measure the held-out horizon NRMSE, keep the step only if the fall is significant
//!    (paired sign-flip test over blocks), repeat.

use serde::Serialize;

use crate::data::{Table, N_JOINTS};
pub mod refit;

use crate::dynamics::{one_step_rows, DynamicsModel};
use crate::physics::{
    calibrate, default_free_of, nrmse, rollout, rollout_mechanics, CalibrateOptions, FitReport,
    PhysicsModel, Prepared, Rollout,
};
use crate::plant::config::{effect_spec, Diagnosis, EFFECTS};
use crate::plant::PlantConfig;
use crate::rng::Rng;

/// The physical candidates, in the effect table's order: every effect it marks
/// `Diagnosis::Candidate`.
pub fn candidates() -> impl Iterator<Item = &'static str> {
    EFFECTS
        .iter()
        .filter(|e| matches!(e.diagnosis, Diagnosis::Candidate { .. }))
        .map(|e| e.name)
}

/// A model to diagnose.
#[derive(Debug, Clone)]
pub enum Model {
    Physics(PhysicsModel),
    Gp(DynamicsModel),
}

impl Model {
    /// Reads a model file of either kind (by its `format` field).
    pub fn from_json(text: &str) -> Result<Model, String> {
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|e| format!("not a model file (JSON: {e})"))?;
        match v.get("format").and_then(|f| f.as_str()) {
            Some(crate::physics::PHYSICS_FORMAT) => {
                PhysicsModel::from_json(text).map(Model::Physics)
            }
            Some(crate::dynamics::MODEL_FORMAT) => DynamicsModel::from_json(text).map(Model::Gp),
            Some(other) => Err(format!("unknown model format `{other}`")),
            None => Err("not a pam model file (no `format` field)".into()),
        }
    }

    /// The model file's text.
    pub fn to_json(&self) -> String {
        match self {
            Model::Physics(m) => m.to_json(),
            Model::Gp(m) => m.to_json(),
        }
    }

    pub fn kind(&self) -> &'static str {
        match self {
            Model::Physics(_) => "physics",
            Model::Gp(_) => "gp",
        }
    }
}

/// Options of a diagnosis.
#[derive(Debug, Clone)]
pub struct Options {
    /// Rows between re-anchoring for the horizon error (physics models).
    pub horizon: usize,
    /// Rows per block of the cross-fitting and the null.
    pub block: usize,
    pub permutations: usize,
    pub alpha: f64,
    /// Smallest held-out fraction of variance an effect must explain to be reported.
    pub min_score: f64,
    /// Smallest estimated size (times the reference strength) an effect must have to be
    /// flagged: weaker ones are reported, not flagged.
    pub min_scale: f64,
    pub seed: u64,
    /// The reference physics for the signatures of a GP model (physics models use their own).
    pub reference: PlantConfig,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            horizon: 25,
            block: 100,
            permutations: 199,
            alpha: 0.01,
            min_score: 0.05,
            min_scale: 0.25,
            seed: 0,
            reference: PlantConfig::preset("ideal").expect("preset"),
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Effect {
    pub name: String,
    /// Held-out fraction of the signature residual's variance the effect explains.
    pub score: f64,
    /// Circular-shift null; `None` where no test applies (quantization).
    pub p_value: Option<f64>,
    pub significant: bool,
    /// Size of the effect: `scale` (times the reference strength), `delay_ms`, ...
    pub estimate: std::collections::BTreeMap<String, f64>,
    /// Why the data cannot reveal it (then it is not scored), or a note.
    pub note: Option<String>,
    /// The command that adds it.
    pub command: Option<String>,
    /// The screen's score and p when a refit decided (`score` and `p_value` are then the
    /// refit's gain and Holm-corrected p).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub screen: Option<(f64, Option<f64>)>,
}

impl Effect {
    /// Its size as the reports write it: every estimate but the explained fraction (the
    /// score says that), as `name value`.
    pub fn size_text(&self) -> String {
        let est: Vec<String> = self
            .estimate
            .iter()
            .filter(|(k, _)| k.as_str() != "explained_fraction")
            .map(|(k, v)| format!("{k} {v:.3}"))
            .collect();
        est.join(", ")
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct RegimeBin {
    pub label: String,
    pub rows: usize,
    /// Per joint: RMS and mean of the horizon angle error (rad).
    pub rms: [f64; N_JOINTS],
    pub mean: [f64; N_JOINTS],
}

#[derive(Debug, Clone, Serialize)]
pub struct Regime {
    pub name: String,
    pub bins: Vec<RegimeBin>,
    /// Largest over joints of (largest bin RMS / smallest bin RMS).
    pub contrast: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Window {
    pub t_start: f64,
    pub t_end: f64,
    /// RMS of the horizon error in the window over the overall RMS (mean over joints).
    pub ratio: f64,
    pub worst_joint: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct Excitation {
    pub duration_s: f64,
    pub reversals: [usize; N_JOINTS],
    pub max_speed: [f64; N_JOINTS],
    pub max_command_step: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub model_kind: String,
    pub model_effects: Vec<String>,
    pub rows: usize,
    pub horizon: usize,
    pub nrmse_one_step: [f64; N_JOINTS],
    pub nrmse_horizon: [f64; N_JOINTS],
    pub nrmse_free_run: [f64; N_JOINTS],
    pub excitation: Excitation,
    /// Ordered: significant effects by score, then the rest by score, then untestable ones.
    pub effects: Vec<Effect>,
    pub regimes: Vec<Regime>,
    pub worst_windows: Vec<Window>,
    /// Encoder resolution found in the angles (rad, per joint; 0 when not quantised).
    pub resolution: [f64; N_JOINTS],
    /// The one-step NRMSE the encoder's rounding alone gives (resolution / sqrt(12) / range).
    pub noise_floor_nrmse: [f64; N_JOINTS],
    /// What decided `significant`: `refit` (each candidate refitted, `refit::decide`),
    /// `screen` (a GP model's signatures) or `none` (a physics model without a training
    /// recording: the screen orders, it does not decide).
    pub decided_by: String,
    /// The base model does not fit, and what would help (never reported as an effect).
    pub base_misfit: Option<String>,
    #[serde(skip)]
    pub series: Series,
}

/// What the plot shows.
#[derive(Debug, Clone, Default)]
pub struct Series {
    pub t: Vec<f64>,
    pub measured: Vec<[f64; N_JOINTS]>,
    pub horizon: Vec<[f64; N_JOINTS]>,
    pub free_run: Vec<[f64; N_JOINTS]>,
}

impl Report {
    pub fn significant(&self) -> Vec<&Effect> {
        self.effects.iter().filter(|e| e.significant).collect()
    }
}

fn mean_of(v: &[f64; N_JOINTS]) -> f64 {
    v.iter().sum::<f64>() / N_JOINTS as f64
}

/// Residual and its candidate signature families on the scored rows.
struct Scoring {
    rows: Vec<usize>,
    /// Per channel (joint or muscle), the residual on `rows`.
    y: Vec<Vec<f64>>,
    block: usize,
    /// Per channel, nuisance features fitted alongside every family: the directions in which
    /// the model's own free parameters move the prediction (so that an effect only scores
    /// what recalibrating the model could not absorb).
    nuisance: Vec<Vec<Vec<f64>>>,
    /// The two folds: alternating blocks, and their complement.
    folds: [Vec<bool>; 2],
    /// Cross-fitted SSE of the nuisance alone (the baseline every family is judged against).
    sse0: f64,
}

/// Least-squares coefficients of `y` on `[1, cols...]` over the rows with `mask[i]`
/// (a 1e-9 relative ridge keeps near-collinear columns solvable); intercept only if the
/// normal equations are singular.
fn lstsq(y: &[f64], cols: &[&[f64]], mask: &[bool]) -> Vec<f64> {
    let k = cols.len() + 1;
    let mut a = vec![0.0; k * k];
    let mut b = vec![0.0; k];
    let mut row = vec![0.0; k];
    for i in 0..y.len() {
        if !mask[i] {
            continue;
        }
        row[0] = 1.0;
        for (c, f) in cols.iter().enumerate() {
            row[c + 1] = f[i];
        }
        for p in 0..k {
            b[p] += row[p] * y[i];
            for q in 0..k {
                a[p * k + q] += row[p] * row[q];
            }
        }
    }
    let tr: f64 = (0..k).map(|p| a[p * k + p]).sum::<f64>() / k as f64;
    for p in 0..k {
        a[p * k + p] += 1e-9 * tr + 1e-300;
    }
    crate::linalg::solve(&a, &b, k).unwrap_or_else(|| {
        let mut z = vec![0.0; k];
        z[0] = b[0] / a[0].max(1e-300);
        z
    })
}

/// The fitted value at row `i`.
fn fitted(beta: &[f64], cols: &[&[f64]], i: usize) -> f64 {
    beta[0]
        + cols
            .iter()
            .zip(&beta[1..])
            .map(|(f, b)| b * f[i])
            .sum::<f64>()
}

/// Least squares fitted on rows with `train[i]`, its SSE on the others.
fn heldout_sse(y: &[f64], cols: &[&[f64]], train: &[bool]) -> f64 {
    let beta = lstsq(y, cols, train);
    (0..y.len())
        .filter(|&i| !train[i])
        .map(|i| (y[i] - fitted(&beta, cols, i)).powi(2))
        .sum()
}

impl Scoring {
    fn new(rows: Vec<usize>, y: Vec<Vec<f64>>, block: usize, nuisance: Vec<Vec<Vec<f64>>>) -> Self {
        let a: Vec<bool> = (0..rows.len()).map(|i| (i / block) % 2 == 0).collect();
        let b = a.iter().map(|v| !v).collect();
        let mut sc = Scoring {
            rows,
            y,
            block,
            nuisance,
            folds: [a, b],
            sse0: 0.0,
        };
        sc.sse0 = (0..sc.y.len())
            .map(|j| {
                let nu = sc.nuisance_of(j);
                sc.folds
                    .iter()
                    .map(|f| heldout_sse(&sc.y[j], &nu, f))
                    .sum::<f64>()
            })
            .sum();
        sc
    }

    fn nuisance_of(&self, j: usize) -> Vec<&[f64]> {
        self.nuisance
            .get(j)
            .map_or(Vec::new(), |v| v.iter().map(|c| c.as_slice()).collect())
    }

    /// Held-out fraction of variance explained by `family` (per channel: features on `rows`)
    /// beyond the nuisance, pooled over channels; `shift` rotates the family in time (the
    /// null).
    fn score(&self, family: &[Vec<Vec<f64>>], shift: usize) -> f64 {
        let n = self.rows.len();
        let mut sse = 0.0;
        for j in 0..self.y.len() {
            let shifted: Vec<Vec<f64>> = family[j]
                .iter()
                .map(|f| (0..n).map(|i| f[(i + shift) % n]).collect())
                .collect();
            let mut cols = self.nuisance_of(j);
            cols.extend(shifted.iter().map(|c| c.as_slice()));
            sse += self
                .folds
                .iter()
                .map(|f| heldout_sse(&self.y[j], &cols, f))
                .sum::<f64>();
        }
        if self.sse0 > 0.0 {
            1.0 - sse / self.sse0
        } else {
            0.0
        }
    }

    /// Score and its p-value against `b` circular shifts of at least two blocks.
    fn test(&self, family: &[Vec<Vec<f64>>], b: usize, rng: &mut Rng) -> (f64, f64) {
        let obs = self.score(family, 0);
        let n = self.rows.len();
        let lo = 2 * self.block;
        // A score that is not a number (a simulation that blew up on extreme data) is no
        // evidence: it must not win against every shift by never comparing.
        if n <= 2 * lo || !obs.is_finite() {
            return (obs, 1.0);
        }
        let mut ge = 0;
        for _ in 0..b {
            let s = lo + rng.below(n - 2 * lo);
            if self.score(family, s) >= obs {
                ge += 1;
            }
        }
        (obs, (1 + ge) as f64 / (1 + b) as f64)
    }

    /// The effect's size in units of its reference signature: per channel, least squares of
    /// the residual on the nuisance and the whole family together; the family's fitted part
    /// `sum_k beta_k f_k` is projected on the reference signature `f_1`, pooled over
    /// channels by energy. 1 means "as strong as the reference", 0 "absent"; a negative
    /// size is the effect running backwards (not physical).
    fn coefficient(&self, family: &[Vec<Vec<f64>>]) -> f64 {
        if family.len() < self.y.len() || family.iter().any(|f| f.is_empty()) {
            return f64::NAN;
        }
        let (mut num, mut den) = (0.0, 0.0);
        let all = vec![true; self.rows.len()];
        for j in 0..self.y.len() {
            let mut cols = self.nuisance_of(j);
            let k0 = cols.len() + 1;
            cols.extend(family[j].iter().map(|c| c.as_slice()));
            let beta = lstsq(&self.y[j], &cols, &all);
            let f1 = &family[j][0];
            let m1 = f1.iter().sum::<f64>() / f1.len() as f64;
            for i in 0..f1.len() {
                let part: f64 = family[j]
                    .iter()
                    .zip(&beta[k0..])
                    .map(|(f, b)| b * f[i])
                    .sum();
                num += part * (f1[i] - m1);
                den += (f1[i] - m1).powi(2);
            }
        }
        if den > 0.0 {
            num / den
        } else {
            0.0
        }
    }
}

/// Rows where every series is finite.
fn scored_rows(valid: &[bool]) -> Vec<usize> {
    (0..valid.len()).filter(|&i| valid[i]).collect()
}

/// Low-pass cut-off (Hz) of the velocities the reference physics of a GP is anchored to (a
/// physics model carries its own, `pam calibrate --cutoff`, default 10).
const GP_CUTOFF_HZ: f64 = 10.0;

/// Rows a pressure prediction runs before it is anchored again (at the simulator's 100 Hz,
/// 100 ms: about twice the valves' time constant, and twice the longest dead time scanned).
const PNEUMATIC_HORIZON: usize = 10;

/// What a one-step prediction is compared on.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Channels {
    /// Joint velocities of the mechanics alone (pressures forced to the measured ones).
    Mechanics,
    /// Muscle pressures of the pneumatics, up to [`PNEUMATIC_HORIZON`] steps after anchoring
    /// to the measured state: a dead time's effect builds up over the steps, while the
    /// pressure sensor's noise does not, so the signature stands out of the noise.
    Pressures,
    /// Joint velocities of the whole model (a GP's residual mixes pneumatics and mechanics).
    Full,
}

/// One-step predictions per channel on `rows`.
fn predict_channels(
    c: &PlantConfig,
    data: &Prepared,
    rows: &[usize],
    ch: Channels,
) -> Vec<Vec<f64>> {
    let r = match ch {
        Channels::Mechanics => rollout_mechanics(c, data),
        Channels::Pressures => rollout(c, data, Some(PNEUMATIC_HORIZON)),
        Channels::Full => rollout(c, data, Some(1)),
    };
    match ch {
        Channels::Pressures => (0..crate::data::N_MUSCLES)
            .map(|m| rows.iter().map(|&i| r.p[i][m]).collect())
            .collect(),
        _ => (0..N_JOINTS)
            .map(|j| rows.iter().map(|&i| r.dq[i][j]).collect())
            .collect(),
    }
}

/// Per channel, `c`'s one-step prediction minus the base's `r0`, non-finite as 0; the
/// mechanics' differences winsorised (stick-slip spikes).
fn difference(
    c: &PlantConfig,
    r0: &[Vec<f64>],
    data: &Prepared,
    rows: &[usize],
    ch: Channels,
) -> Vec<Vec<f64>> {
    predict_channels(c, data, rows, ch)
        .iter()
        .zip(r0)
        .map(|(a, b)| {
            let mut d: Vec<f64> = a
                .iter()
                .zip(b)
                .map(|(x, y)| if (x - y).is_finite() { x - y } else { 0.0 })
                .collect();
            if ch != Channels::Full {
                winsorize(&mut d);
            }
            d
        })
        .collect()
}

/// The change an effect causes in the one-step prediction, per channel on `rows`.
fn signature(
    base: &PlantConfig,
    r0: &[Vec<f64>],
    data: &Prepared,
    rows: &[usize],
    ch: Channels,
    edit: impl Fn(&mut PlantConfig),
) -> Vec<Vec<f64>> {
    let mut c = base.clone();
    edit(&mut c);
    difference(&c, r0, data, rows, ch)
}

/// Per channel, the change of the one-step prediction when each free parameter moves by 5%
/// of its typical size (columns without any effect dropped).
fn nuisance(
    base: &PlantConfig,
    free: &[crate::physics::FreeParam],
    data: &Prepared,
    rows: &[usize],
    ch: Channels,
    r0: &[Vec<f64>],
) -> Vec<Vec<Vec<f64>>> {
    let mut out: Vec<Vec<Vec<f64>>> = vec![Vec::new(); r0.len()];
    for fp in free {
        let v = crate::physics::get_param(base, fp);
        let step = 0.05 * v.abs().max(1e-3 * (fp.max - fp.min)).max(1e-9);
        let v2 = if v + step <= fp.max {
            v + step
        } else {
            v - step
        };
        let mut c = base.clone();
        crate::physics::set_param(&mut c, fp, v2);
        if c.validate().is_err() {
            continue;
        }
        for (ch_out, d) in out.iter_mut().zip(difference(&c, r0, data, rows, ch)) {
            if d.iter().any(|x| x.abs() > 1e-12) {
                ch_out.push(d);
            }
        }
    }
    out
}

/// Clips a series to its 0.5% and 99.5% quantiles: stick-slip friction makes sensitivities
/// and residuals spike at a few rows, which would otherwise dominate the least squares.
fn winsorize(v: &mut [f64]) {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.len() < 200 {
        return;
    }
    s.sort_by(|a, b| a.total_cmp(b));
    let (lo, hi) = (s[s.len() / 200], s[s.len() - 1 - s.len() / 200]);
    for x in v.iter_mut() {
        *x = x.clamp(lo, hi);
    }
}

fn enable(c: &mut PlantConfig, e: &str) {
    c.effects.get_mut(e).expect("known effect").enabled = true;
    c.effects.get_mut(e).expect("known effect").scale = 1.0;
}

fn set(c: &mut PlantConfig, e: &str, p: &str, f: impl Fn(f64) -> f64) {
    for v in c.effects.get_mut(e).unwrap().params.get_mut(p).unwrap() {
        *v = f(*v);
    }
}

/// Encoder resolution of one angle series: the smallest common step, if the values sit on
/// its grid (0 when they do not).
fn resolution(q: &[f64]) -> f64 {
    let mut d: Vec<f64> = q
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|&x| x > 1e-12)
        .collect();
    if d.len() < 20 {
        return 0.0;
    }
    d.sort_by(|a, b| a.total_cmp(b));
    let small = d[d.len() / 100];
    let step = {
        let near: Vec<f64> = d.iter().copied().filter(|&x| x < 1.5 * small).collect();
        near[near.len() / 2]
    };
    let on_grid = q
        .iter()
        .filter(|&&x| ((x / step) - (x / step).round()).abs() < 0.02)
        .count();
    if on_grid as f64 >= 0.98 * q.len() as f64 {
        step
    } else {
        0.0
    }
}

/// Zero-crossings of a velocity with at least `thr` on either side.
fn reversals(v: &[f64], thr: f64) -> usize {
    let mut last = 0.0f64;
    let mut n = 0;
    for &x in v {
        if x.abs() < thr {
            continue;
        }
        if last != 0.0 && x.signum() != last.signum() {
            n += 1;
        }
        last = x;
    }
    n
}

fn quantile_edges(v: &[f64], k: usize) -> Vec<f64> {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    s.sort_by(|a, b| a.total_cmp(b));
    if s.is_empty() {
        return vec![];
    }
    (1..k).map(|i| s[i * s.len() / k]).collect()
}

/// Error statistics per bin of a regime; `bin_of(i, j)` is the bin of row `i` for joint `j`
/// (`None`: the row is in no bin for that joint). The contrast is the largest over joints of
/// (largest / smallest bin RMS), over bins with at least 20 rows.
fn regime(
    name: &str,
    labels: &[String],
    bin_of: &dyn Fn(usize, usize) -> Option<usize>,
    err: &[[f64; N_JOINTS]],
) -> Regime {
    let nb = labels.len();
    let mut sum2 = vec![[0.0; N_JOINTS]; nb];
    let mut sum = vec![[0.0; N_JOINTS]; nb];
    let mut cnt = vec![[0usize; N_JOINTS]; nb];
    for (i, e) in err.iter().enumerate() {
        for j in 0..N_JOINTS {
            let Some(b) = bin_of(i, j) else { continue };
            if e[j].is_finite() {
                cnt[b][j] += 1;
                sum2[b][j] += e[j] * e[j];
                sum[b][j] += e[j];
            }
        }
    }
    let bins: Vec<RegimeBin> = (0..nb)
        .map(|b| RegimeBin {
            label: labels[b].clone(),
            rows: cnt[b].iter().sum::<usize>() / N_JOINTS,
            rms: std::array::from_fn(|j| (sum2[b][j] / cnt[b][j].max(1) as f64).sqrt()),
            mean: std::array::from_fn(|j| sum[b][j] / cnt[b][j].max(1) as f64),
        })
        .collect();
    let contrast = (0..N_JOINTS)
        .map(|j| {
            let vals: Vec<f64> = (0..nb)
                .filter(|&b| cnt[b][j] >= 20)
                .map(|b| bins[b].rms[j])
                .collect();
            let hi = vals.iter().copied().fold(0.0, f64::max);
            let lo = vals.iter().copied().fold(f64::MAX, f64::min);
            if lo > 0.0 && lo < f64::MAX {
                hi / lo
            } else {
                1.0
            }
        })
        .fold(1.0, f64::max);
    Regime {
        name: name.into(),
        bins,
        contrast,
    }
}

fn regimes(table: &Table, data: &Prepared, err: &[[f64; N_JOINTS]]) -> Vec<Regime> {
    let n = data.n;
    let mut out = Vec::new();
    // Quantile bins of one quantity: each joint's rows by its own value of it (its own
    // quantiles), so that every column of the table is binned by its own joint. The label
    // gives each joint's interval, in column order, or one interval when they agree (a
    // quantity shared by the joints, such as the elapsed time).
    let quantile_bins = |name: &str, value: &dyn Fn(usize, usize) -> f64, k: usize| {
        let vals: Vec<Vec<f64>> = (0..N_JOINTS)
            .map(|j| (0..n).map(|i| value(i, j)).collect())
            .collect();
        let edges: Vec<Vec<f64>> = vals.iter().map(|v| quantile_edges(v, k)).collect();
        let bins: Vec<Vec<Option<usize>>> = (0..N_JOINTS)
            .map(|j| {
                vals[j]
                    .iter()
                    .map(|x| {
                        (x.is_finite() && edges[j].len() + 1 == k)
                            .then(|| edges[j].iter().filter(|&&e| *x >= e).count())
                    })
                    .collect()
            })
            .collect();
        let interval = |j: usize, b: usize| -> String {
            let e = &edges[j];
            if e.len() + 1 != k {
                return "-".into();
            }
            let lo = if b == 0 { f64::NEG_INFINITY } else { e[b - 1] };
            let hi = if b + 1 == k { f64::INFINITY } else { e[b] };
            format!("[{lo:.3}, {hi:.3})")
        };
        let shared = edges.windows(2).all(|w| w[0] == w[1]);
        let labels: Vec<String> = (0..k)
            .map(|b| {
                if shared {
                    interval(0, b)
                } else {
                    let per: Vec<String> = (0..N_JOINTS).map(|j| interval(j, b)).collect();
                    format!("{}/{k}: {}", b + 1, per.join(" "))
                }
            })
            .collect();
        regime(name, &labels, &|i, j| bins[j][i], err)
    };
    out.push(quantile_bins(
        "speed |dq| (rad/s)",
        &|i, j| data.dqf[i][j].abs(),
        4,
    ));
    out.push(quantile_bins(
        "joint angle q (rad)",
        &|i, j| data.qf[i][j],
        4,
    ));
    out.push(quantile_bins(
        "co-contraction (p_a + p_b) / 2 (bar)",
        &|i, j| 0.5 * (data.p[i][2 * j] + data.p[i][2 * j + 1]),
        3,
    ));
    out.push(quantile_bins(
        "elapsed time t (s)",
        &|i, _| data.t[i] - data.t[0],
        4,
    ));
    // Cumulative pneumatic work proxy: sum of (p_a + p_b) |dq| dt over all joints (bar rad).
    let mut work = vec![0.0; n];
    for i in 1..n {
        let w: f64 = (0..N_JOINTS)
            .map(|j| {
                (data.p[i][2 * j] + data.p[i][2 * j + 1]) * (data.q[i][j] - data.q[i - 1][j]).abs()
            })
            .sum();
        work[i] = work[i - 1] + w;
    }
    out.push(quantile_bins(
        "cumulative pneumatic work (bar rad)",
        &|i, _| work[i],
        4,
    ));
    // Two-sided regimes: each joint classified by its own state.
    let two = |name: &str, a: &str, b: &str, f: &dyn Fn(usize, usize) -> Option<bool>| {
        let labels = [a.to_string(), b.to_string()];
        regime(name, &labels, &|i, j| f(i, j).map(|s| usize::from(!s)), err)
    };
    out.push(two("direction of motion", "dq > 0", "dq < 0", &|i, j| {
        (data.dqf[i][j].abs() > 0.05).then_some(data.dqf[i][j] > 0.0)
    }));
    out.push(two(
        "pressure difference p_a - p_b",
        "rising",
        "falling",
        &|i, j| {
            (i > 0).then(|| {
                let d = |k: usize| data.p[k][2 * j] - data.p[k][2 * j + 1];
                d(i) > d(i - 1)
            })
        },
    ));
    out.push(two(
        "near-zero velocity",
        "|dq| < 0.05 rad/s",
        "moving",
        &|i, j| Some(data.dqf[i][j].abs() < 0.05),
    ));
    // Excitation segment: `episode` or `segment` columns when present.
    for col in ["segment", "episode"] {
        let Some(vals) = table.numeric(col) else {
            continue;
        };
        let mut uniq: Vec<f64> = vals.clone();
        uniq.sort_by(|a, b| a.total_cmp(b));
        uniq.dedup();
        if uniq.len() > 1 && uniq.len() <= 50 {
            let labels: Vec<String> = uniq.iter().map(|u| format!("{col} {u}")).collect();
            let bin: Vec<Option<usize>> = vals
                .iter()
                .map(|v| uniq.iter().position(|u| u == v))
                .collect();
            out.push(regime(
                &format!("excitation {col}"),
                &labels,
                &|i, _| bin[i],
                err,
            ));
        }
    }
    out.sort_by(|a, b| b.contrast.total_cmp(&a.contrast));
    out
}

fn worst_windows(data: &Prepared, err: &[[f64; N_JOINTS]], win: usize) -> Vec<Window> {
    // A window holds one row at least (a second of a recording slower than 1 Hz is none).
    let win = win.max(1);
    let n = data.n;
    let overall: [f64; N_JOINTS] = std::array::from_fn(|j| {
        let v: Vec<f64> = err.iter().map(|e| e[j]).filter(|x| x.is_finite()).collect();
        (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64)
            .sqrt()
            .max(1e-300)
    });
    let mut cands = Vec::new();
    let hop = (win / 2).max(1);
    let mut s = 0;
    while s + win <= n {
        let mut ratio = [0.0; N_JOINTS];
        for j in 0..N_JOINTS {
            let v: Vec<f64> = err[s..s + win]
                .iter()
                .map(|e| e[j])
                .filter(|x| x.is_finite())
                .collect();
            if !v.is_empty() {
                ratio[j] =
                    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt() / overall[j];
            }
        }
        let worst = (0..N_JOINTS)
            .max_by(|&a, &b| ratio[a].total_cmp(&ratio[b]))
            .unwrap_or(0);
        cands.push(Window {
            t_start: data.t[s],
            t_end: data.t[s + win - 1],
            ratio: mean_of(&ratio),
            worst_joint: worst,
        });
        s += hop;
    }
    cands.sort_by(|a, b| b.ratio.total_cmp(&a.ratio));
    let mut out: Vec<Window> = Vec::new();
    for c in cands {
        if out
            .iter()
            .all(|o| c.t_end < o.t_start || c.t_start > o.t_end)
        {
            out.push(c);
        }
        if out.len() == 5 {
            break;
        }
    }
    out
}

/// Diagnoses `model` on the recording `table` (held-out data).
pub fn diagnose(
    model: &Model,
    table: &Table,
    opts: &Options,
    train_path: Option<&str>,
    model_path: &str,
) -> Result<Report, String> {
    let cutoff = match model {
        Model::Physics(m) => m.cutoff_hz,
        Model::Gp(_) => GP_CUTOFF_HZ,
    };
    let data = Prepared::from_table(table, cutoff)?;
    let n = data.n;
    let (base, effects_in) = match model {
        Model::Physics(m) => (m.config()?, m.effects()),
        Model::Gp(_) => (opts.reference.clone(), Vec::new()),
    };
    let h = opts.horizon.max(1);
    // The physics reference's one-step rollouts: the full model, the mechanics alone
    // (measured pressures) and the pneumatics alone; signatures are differences from them.
    let r1 = rollout(&base, &data, Some(1));
    let rm = rollout_mechanics(&base, &data);
    let (sig_y, err_h, nrmse_one, nrmse_h, nrmse_free, series) = match model {
        Model::Physics(_) => {
            let rh = rollout(&base, &data, Some(h));
            let rf = rollout(&base, &data, None);
            let y: Vec<[f64; N_JOINTS]> = (0..n)
                .map(|i| std::array::from_fn(|j| data.dqf[i][j] - rm.dq[i][j]))
                .collect();
            let eh: Vec<[f64; N_JOINTS]> = (0..n)
                .map(|i| {
                    std::array::from_fn(|j| {
                        if rh.valid[i] {
                            data.q[i][j] - rh.q[i][j]
                        } else {
                            f64::NAN
                        }
                    })
                })
                .collect();
            let series = Series {
                t: data.t.clone(),
                measured: data.q.clone(),
                horizon: rh.q.clone(),
                free_run: rf.q.clone(),
            };
            (
                y,
                eh,
                nrmse(&data, &r1),
                nrmse(&data, &rh),
                nrmse(&data, &rf),
                series,
            )
        }
        Model::Gp(g) => {
            let (y, q1) = gp_one_step(g, table, &data)?;
            let one = nrmse_of(&y, &data);
            let (_, free) = crate::dynamics::free_run(g, table, "", 0.05)?;
            let fr: Vec<[f64; N_JOINTS]> = (0..n)
                .map(|i| std::array::from_fn(|j| free.get(j).map_or(f64::NAN, |f| f[i])))
                .collect();
            let free_err: Vec<[f64; N_JOINTS]> = (0..n)
                .map(|i| std::array::from_fn(|j| data.q[i][j] - fr[i][j]))
                .collect();
            let nf = nrmse_of(&free_err, &data);
            let series = Series {
                t: data.t.clone(),
                measured: data.q.clone(),
                horizon: q1,
                free_run: fr,
            };
            (y.clone(), y, one, one, nf, series)
        }
    };
    // Rows scored: every joint's residual and every prediction finite.
    let valid: Vec<bool> = (0..n)
        .map(|i| r1.valid[i] && sig_y[i].iter().all(|v| v.is_finite()))
        .collect();
    let rows = scored_rows(&valid);
    if rows.len() < 4 * opts.block {
        return Err(format!(
            "{} usable rows; the diagnosis needs at least {} (4 blocks)",
            rows.len(),
            4 * opts.block
        ));
    }
    let base_mech = predict_channels(&base, &data, &rows, Channels::Mechanics);
    let base_pneu = predict_channels(&base, &data, &rows, Channels::Pressures);
    let (nu_mech, nu_pneu) = match model {
        Model::Physics(m) => (
            nuisance(
                &base,
                &m.free,
                &data,
                &rows,
                Channels::Mechanics,
                &base_mech,
            ),
            nuisance(
                &base,
                &m.free,
                &data,
                &rows,
                Channels::Pressures,
                &base_pneu,
            ),
        ),
        Model::Gp(_) => (Vec::new(), Vec::new()),
    };
    let sc = Scoring::new(
        rows.clone(),
        (0..N_JOINTS)
            .map(|j| {
                let mut v: Vec<f64> = rows.iter().map(|&i| sig_y[i][j]).collect();
                winsorize(&mut v);
                v
            })
            .collect(),
        opts.block,
        nu_mech,
    );
    // Pneumatic residual: measured minus predicted pressure, up to PNEUMATIC_HORIZON steps
    // after anchoring.
    let sc_p = Scoring::new(
        rows.clone(),
        (0..crate::data::N_MUSCLES)
            .map(|m| {
                rows.iter()
                    .enumerate()
                    .map(|(k, &i)| data.p[i][m] - base_pneu[m][k])
                    .collect()
            })
            .collect(),
        opts.block,
        nu_pneu,
    );
    // The excitation: what the data can reveal.
    let dt = data.dt;
    let duration = n as f64 * dt;
    let exc = Excitation {
        duration_s: duration,
        reversals: std::array::from_fn(|j| {
            reversals(&data.dqf.iter().map(|r| r[j]).collect::<Vec<_>>(), 0.05)
        }),
        max_speed: std::array::from_fn(|j| data.dqf.iter().map(|r| r[j].abs()).fold(0.0, f64::max)),
        max_command_step: data
            .p_des
            .windows(2)
            .map(|w| {
                (0..w[0].len())
                    .map(|m| (w[1][m] - w[0][m]).abs())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max),
    };
    let max_rev = *exc.reversals.iter().max().unwrap_or(&0);
    let max_speed = exc.max_speed.iter().copied().fold(0.0, f64::max);
    let cannot = |e: &str| -> Option<String> {
        match e {
            "hysteresis" | "friction" if max_rev < 4 => Some(format!(
                "the data has {max_rev} velocity reversals (at least 4 on one joint needed)"
            )),
            "viscous" | "slack" if max_speed < 0.5 => Some(format!(
                "no fast segment: the fastest joint moves at {max_speed:.2} rad/s (0.5 needed)"
            )),
            "delay" if exc.max_command_step < 0.02 => Some(format!(
                "commands change by at most {:.3} bar per step: too smooth to reveal a delay",
                exc.max_command_step
            )),
            "thermal" if duration < 20.0 => Some(format!(
                "{duration:.1} s of data: too short for a thermal drift (20 s needed)"
            )),
            _ => None,
        }
    };
    let mut rng = Rng::stream(opts.seed, 0xd1a6);
    let command = |e: &str| -> String {
        let train = train_path.unwrap_or("TRAIN.parquet");
        match model {
            Model::Physics(_) => format!(
                "pam calibrate {train} --model {model_path} --with {e} -o {}",
                model_path
                    .strip_suffix(".json")
                    .map_or(format!("{model_path}+{e}"), |s| format!("{s}+{e}.json"))
            ),
            Model::Gp(g) => format!(
                "pam fit-gp {train} --features '{},{}' {} -o {}",
                g.features,
                gp_terms(e),
                g.fit_flags(),
                model_path
                    .strip_suffix(".json")
                    .map_or(format!("{model_path}+{e}"), |s| format!("{s}+{e}.json"))
            ),
        }
    };
    let physics = matches!(model, Model::Physics(_));
    // The reference dead time (the plant's default), the unit of the delay's `scale`.
    let reference_delay_ms = crate::plant::config::effect_spec("delay")
        .and_then(|e| e.params.iter().find(|p| p.name == "delay_ms"))
        .map_or(12.0, |p| p.default[0]);
    let mut effects = Vec::new();
    // The significant mechanical families, removed before the missing-state test.
    let mut families: Vec<Vec<Vec<Vec<f64>>>> = Vec::new();
    for e in candidates() {
        if effects_in.iter().any(|x| x == e) {
            continue;
        }
        let no_gp_form = (!physics && gp_terms(e).is_empty()).then(|| {
            "a GP of each joint apart has no term for it (name the other joints' columns, \
             e.g. q_2[t..t-1], in --features to let the GP learn it)"
                .to_string()
        });
        if let Some(why) = no_gp_form.or_else(|| cannot(e)) {
            effects.push(Effect {
                name: e.into(),
                score: 0.0,
                p_value: None,
                significant: false,
                estimate: Default::default(),
                note: Some(format!("not testable: {why}")),
                command: None,
                screen: None,
            });
            continue;
        }
        // Delay acts on the pneumatics: physics models are scored on the pressure residual.
        // A GP's residual mixes both, so its delay signature is the whole model's velocity.
        let base_full;
        let (ch, scr, r0) = match (e, model) {
            ("delay", Model::Physics(_)) => (Channels::Pressures, &sc_p, &base_pneu),
            ("delay", Model::Gp(_)) => {
                // The base's one-step velocities: `r1`, already simulated.
                base_full = (0..N_JOINTS)
                    .map(|j| rows.iter().map(|&i| r1.dq[i][j]).collect())
                    .collect::<Vec<Vec<f64>>>();
                (Channels::Full, &sc, &base_full)
            }
            _ => (Channels::Mechanics, &sc, &base_mech),
        };
        let sig = |edit: &dyn Fn(&mut PlantConfig)| signature(&base, r0, &data, &rows, ch, edit);
        let mut estimate = std::collections::BTreeMap::new();
        let family: Vec<Vec<Vec<f64>>> = match e {
            "delay" => {
                // Scan the dead time and keep the best-scoring signature. Short delays act
                // linearly (the signature of `k x ms` is about `k` times that of `ms`), so
                // the estimate is the scanned delay times the signature's fitted size.
                let mut best = (f64::NAN, 0.0, Vec::new());
                for ms in [4.0, 8.0, 12.0, 16.0, 24.0, 32.0, 48.0] {
                    let f = sig(&|c| {
                        enable(c, "delay");
                        set(c, "delay", "delay_ms", |_| ms);
                    });
                    let fam: Vec<Vec<Vec<f64>>> = f.into_iter().map(|x| vec![x]).collect();
                    let s = scr.score(&fam, 0);
                    // The first scanned delay stands until a finite score beats it.
                    if best.2.is_empty() || s > best.0 || (best.0.is_nan() && s.is_finite()) {
                        best = (s, ms, fam);
                    }
                }
                if physics {
                    let ms = best.1 * scr.coefficient(&best.2);
                    estimate.insert("delay_ms".into(), ms);
                    estimate.insert("scale".into(), ms / reference_delay_ms);
                } else {
                    estimate.insert("delay_ms".into(), best.1);
                }
                best.2
            }
            _ => {
                let f1 = sig(&|c| enable(c, e));
                let f2 = sig(&|c| {
                    enable(c, e);
                    match e {
                        "hysteresis" => set(c, e, "length_scale", |v| 4.0 * v),
                        "friction" => {
                            let cou = c.effects[e].params["coulomb"].clone();
                            c.effects
                                .get_mut(e)
                                .unwrap()
                                .params
                                .insert("stiction".into(), cou);
                        }
                        "slack" => set(c, e, "slack", |v| 2.0 * v),
                        "thermal" => set(c, e, "time_constant", |v| 0.25 * v),
                        _ => c.effects.get_mut(e).unwrap().scale = 2.0,
                    }
                });
                let fam: Vec<Vec<Vec<f64>>> = (0..f1.len())
                    .map(|j| {
                        if e == "viscous" {
                            vec![f1[j].clone()]
                        } else {
                            vec![f1[j].clone(), f2[j].clone()]
                        }
                    })
                    .collect();
                if physics {
                    estimate.insert("scale".into(), scr.coefficient(&fam));
                }
                fam
            }
        };
        let (score, p) = scr.test(&family, opts.permutations, &mut rng);
        // A size is measured against a physics model's own prediction; a GP's residual is in
        // other units and has partly learned the effect, so there only the score counts.
        let size_ok = !physics || estimate.get("scale").is_some_and(|&v| v >= opts.min_scale);
        let significant = p <= opts.alpha && score >= opts.min_score && size_ok;
        estimate.insert("explained_fraction".into(), score);
        effects.push(Effect {
            name: e.into(),
            score,
            p_value: Some(p),
            significant,
            estimate,
            note: None,
            command: Some(command(e)),
            screen: None,
        });
        if significant && ch == Channels::Mechanics {
            families.push(family);
        }
    }
    // Missing state: the residual's predictability from its own past (10, 20, 40 rows back,
    // beyond the filter's memory) after the significant effects.
    {
        let nr = rows.len();
        let mut resid = sc.y.clone();
        if !families.is_empty() {
            for j in 0..N_JOINTS {
                // In-sample removal (the partial residual).
                let cols: Vec<&[f64]> = families
                    .iter()
                    .flat_map(|f| f[j].iter().map(|c| c.as_slice()))
                    .collect();
                let beta = lstsq(&resid[j], &cols, &vec![true; nr]);
                let fit: Vec<f64> = (0..nr).map(|i| fitted(&beta, &cols, i)).collect();
                for (r, f) in resid[j].iter_mut().zip(fit) {
                    *r -= f;
                }
            }
        }
        let lagged: Vec<Vec<Vec<f64>>> = (0..N_JOINTS)
            .map(|j| {
                [10usize, 20, 40]
                    .iter()
                    .map(|&l| {
                        (0..nr)
                            .map(|i| if i >= l { resid[j][i - l] } else { 0.0 })
                            .collect()
                    })
                    .collect()
            })
            .collect();
        let sc2 = Scoring::new(rows.clone(), resid, opts.block, sc.nuisance.clone());
        let (score, p) = sc2.test(&lagged, opts.permutations, &mut rng);
        let significant = p <= opts.alpha && score >= opts.min_score;
        effects.push(Effect {
            name: "missing-state".into(),
            score,
            p_value: Some(p),
            significant,
            estimate: [("explained_fraction".to_string(), score)]
                .into_iter()
                .collect(),
            note: Some(
                "the residual is predictable from its own past: an unobserved state no candidate \
                 effect explains (add lagged states, e.g. a GP with q[t..t-3])"
                    .into(),
            ),
            command: match model {
                Model::Gp(_) => Some(command("missing-state")),
                Model::Physics(_) => None,
            },
            screen: None,
        });
    }
    // Quantisation: the encoder floor.
    let res: [f64; N_JOINTS] =
        std::array::from_fn(|j| resolution(&data.q.iter().map(|r| r[j]).collect::<Vec<_>>()));
    let floor: [f64; N_JOINTS] =
        std::array::from_fn(|j| res[j] / 12f64.sqrt() / data.range_of_joint(j));
    if res.iter().any(|&r| r > 0.0) {
        // The model is at the floor when every quantised joint is: one joint predicted to
        // its encoder's resolution says nothing of the others.
        let ratio = (0..N_JOINTS)
            .filter(|&j| res[j] > 0.0)
            .map(|j| floor[j] / nrmse_one[j].max(1e-300))
            .fold(f64::INFINITY, f64::min);
        let mut est = std::collections::BTreeMap::new();
        est.insert(
            "resolution_deg".to_string(),
            res.iter().copied().fold(0.0, f64::max).to_degrees(),
        );
        est.insert("floor_over_one_step_nrmse".to_string(), ratio);
        effects.push(Effect {
            name: "quantization".into(),
            score: ratio.min(1.0).powi(2),
            p_value: None,
            significant: false,
            estimate: est,
            note: Some(format!(
                "encoder floor: rounding alone gives a one-step NRMSE of {:.2e}; {}",
                floor.iter().copied().fold(0.0, f64::max),
                if ratio > 0.67 {
                    "the model is at the noise floor: stop here"
                } else {
                    "the model is above it"
                }
            )),
            command: None,
            screen: None,
        });
    }
    effects.sort_by(|a, b| {
        let key = |e: &Effect| (e.significant, e.p_value.is_some(), e.score);
        let (ka, kb) = (key(a), key(b));
        kb.0.cmp(&ka.0)
            .then(kb.1.cmp(&ka.1))
            .then(kb.2.total_cmp(&ka.2))
    });
    Ok(Report {
        model_kind: model.kind().into(),
        model_effects: effects_in,
        rows: rows.len(),
        horizon: h,
        nrmse_one_step: nrmse_one,
        nrmse_horizon: nrmse_h,
        nrmse_free_run: nrmse_free,
        excitation: exc,
        effects,
        regimes: regimes(table, &data, &err_h),
        worst_windows: worst_windows(&data, &err_h, (1.0 / dt).round() as usize),
        resolution: res,
        noise_floor_nrmse: floor,
        decided_by: if physics { "none" } else { "screen" }.into(),
        base_misfit: None,
        series,
    })
}

/// GP feature terms that carry an effect (`pam fit-gp --features`): the effect table's, and
/// lagged angles for a missing state.
pub fn gp_terms(effect: &str) -> &'static str {
    match effect_spec(effect).map(|e| e.diagnosis) {
        Some(Diagnosis::Candidate { gp_terms, .. }) => gp_terms,
        _ => "q[t-1..t-3]",
    }
}

/// One step of the ladder.
#[derive(Debug, Clone, Serialize)]
pub struct LadderStep {
    pub step: usize,
    /// The effect added (None for the starting model).
    pub added: Option<String>,
    pub effects: Vec<String>,
    /// Held-out horizon NRMSE per joint and its mean.
    pub nrmse: [f64; N_JOINTS],
    pub mean_nrmse: f64,
    /// Paired sign-flip test of the fall against the previous step.
    pub p_value: Option<f64>,
    pub accepted: bool,
    pub fit: Option<FitReport>,
}

/// Mean squared range-normalised horizon error per block of the held-out data.
fn block_mse(data: &Prepared, r: &Rollout, block: usize) -> Vec<f64> {
    let ranges: [f64; N_JOINTS] = std::array::from_fn(|j| data.range_of_joint(j));
    let mut out = Vec::new();
    let (mut s, mut k) = (0.0, 0usize);
    for i in 0..data.n {
        if r.valid[i] {
            for j in 0..N_JOINTS {
                let e = (data.q[i][j] - r.q[i][j]) / ranges[j];
                if e.is_finite() {
                    s += e * e;
                    k += 1;
                }
            }
        }
        if (i + 1) % block == 0 && k > 0 {
            out.push(s / k as f64);
            s = 0.0;
            k = 0;
        }
    }
    out
}

/// One-sided paired sign-flip test that `after` is below `before` on average.
fn paired_test(before: &[f64], after: &[f64], b: usize, rng: &mut Rng) -> f64 {
    let d: Vec<f64> = before.iter().zip(after).map(|(x, y)| x - y).collect();
    let obs: f64 = d.iter().sum();
    let mut ge = 0;
    for _ in 0..b {
        let s: f64 = d
            .iter()
            .map(|x| if rng.below(2) == 0 { *x } else { -*x })
            .sum();
        if s >= obs {
            ge += 1;
        }
    }
    (1 + ge) as f64 / (1 + b) as f64
}

/// The ladder: add the most evident significant effect, refit on `train` (a physics model
/// is recalibrated with the effect switched on; a GP is refitted with the features that
/// carry it, [`gp_terms`]), keep the step if a paired sign-flip test over blocks says the
/// held-out error fell (p <= alpha and at least 2 %), else try the next candidate; stop when
/// no candidate is left. The error is the horizon NRMSE for a physics model and the
/// one-step NRMSE for a GP.
#[allow(clippy::too_many_arguments)]
pub fn ladder(
    model: &Model,
    train: &Table,
    test: &Table,
    opts: &Options,
    train_path: &str,
    model_path: &str,
    max_steps: usize,
    mut log: impl FnMut(&str),
) -> Result<(Vec<LadderStep>, Model, Vec<Report>), String> {
    let cutoff = match model {
        Model::Physics(m) => m.cutoff_hz,
        Model::Gp(_) => GP_CUTOFF_HZ,
    };
    let test_data = Prepared::from_table(test, cutoff)?;
    let train_data = Prepared::from_table(train, cutoff)?;
    let evaluate = |m: &Model| -> Result<([f64; N_JOINTS], Vec<f64>), String> {
        match m {
            Model::Physics(pm) => {
                let r = rollout(&pm.config()?, &test_data, Some(opts.horizon.max(1)));
                Ok((nrmse(&test_data, &r), block_mse(&test_data, &r, opts.block)))
            }
            Model::Gp(g) => gp_errors(g, test, &test_data, opts.block),
        }
    };
    let mut current = model.clone();
    let (first, mut prev_blocks) = evaluate(&current)?;
    let effects_of = |m: &Model, added: &[String]| match m {
        Model::Physics(pm) => pm.effects(),
        Model::Gp(_) => added.to_vec(),
    };
    let mut added: Vec<String> = Vec::new();
    let mut steps = vec![LadderStep {
        step: 0,
        added: None,
        effects: effects_of(&current, &added),
        nrmse: first,
        mean_nrmse: mean_of(&first),
        p_value: None,
        accepted: true,
        fit: match &current {
            Model::Physics(pm) => pm.fit.clone(),
            Model::Gp(_) => None,
        },
    }];
    let mut reports = Vec::new();
    let mut rng = Rng::stream(opts.seed, 0x1add);
    let mut tried: Vec<String> = Vec::new();
    for _ in 1..=max_steps {
        let rep = diagnose(&current, test, opts, Some(train_path), model_path)?;
        // A GP can also take lagged states for a missing state.
        let addable = |name: &str| {
            candidates().any(|c| c == name)
                || (name == "missing-state" && matches!(current, Model::Gp(_)))
        };
        let queue: Vec<String> = rep
            .effects
            .iter()
            .filter(|e| e.significant && addable(&e.name) && !tried.contains(&e.name))
            .map(|e| e.name.clone())
            .collect();
        reports.push(rep);
        if queue.is_empty() {
            log("ladder: no further significant effect; stop");
            break;
        }
        // The strongest candidate first; a rejected one gives way to the next.
        let mut taken = false;
        for e in queue {
            tried.push(e.clone());
            log(&format!(
                "ladder step {}: adding {e}, {}",
                steps.len(),
                if matches!(current, Model::Gp(_)) {
                    "refitting"
                } else {
                    "recalibrating"
                }
            ));
            let (next, fit) = match &current {
                Model::Physics(pm) => {
                    let mut cfg = pm.config()?;
                    enable(&mut cfg, &e);
                    let mut free = pm.free.clone();
                    free.extend(default_free_of(&cfg, &e));
                    let copts = CalibrateOptions {
                        horizon: pm.horizon,
                        ..CalibrateOptions::default()
                    };
                    let (fitted, fit) = calibrate(&cfg, &train_data, &mut free, &copts, |_, _| {})?;
                    let mut m = PhysicsModel::new(&fitted, free, pm.cutoff_hz, pm.horizon);
                    m.fit = Some(fit.clone());
                    m.data = pm.data.clone();
                    m.provenance = pm.provenance.clone();
                    (Model::Physics(m), Some(fit))
                }
                Model::Gp(g) => {
                    let text = format!("{},{}", g.features, gp_terms(&e));
                    let refit = crate::data::features::FeatureSpec::parse(&text)
                        .and_then(|spec| DynamicsModel::fit(train, &g.fit_spec(spec)));
                    match refit {
                        Ok(mut m) => {
                            m.provenance = g.provenance.clone();
                            m.provenance
                                .insert("training_data".into(), train_path.to_string());
                            (Model::Gp(m), None)
                        }
                        Err(why) => {
                            log(&format!("ladder: cannot add {e} to the GP: {why}"));
                            continue;
                        }
                    }
                }
            };
            let (after, blocks) = match (evaluate(&next), &next) {
                (Ok(v), _) => v,
                (Err(why), Model::Gp(_)) => {
                    log(&format!("ladder: cannot evaluate the GP with {e}: {why}"));
                    continue;
                }
                (Err(why), _) => return Err(why),
            };
            let p = paired_test(&prev_blocks, &blocks, 999, &mut rng);
            let last = steps.iter().rev().find(|s| s.accepted).expect("step 0");
            let gain = 1.0 - mean_of(&after) / mean_of(&last.nrmse);
            let accepted = p <= opts.alpha && gain >= 0.02;
            let mut with = added.clone();
            with.push(e.clone());
            let mut effects = effects_of(&next, &with);
            effects.sort();
            steps.push(LadderStep {
                step: steps.len(),
                added: Some(e.clone()),
                effects,
                nrmse: after,
                mean_nrmse: mean_of(&after),
                p_value: Some(p),
                accepted,
                fit,
            });
            if !accepted {
                log(&format!(
                    "ladder: adding {e} does not lower the held-out error significantly \
                     (p = {p:.3}, {:.1}%)",
                    100.0 * gain
                ));
                continue;
            }
            current = next;
            added = with;
            prev_blocks = blocks;
            taken = true;
            break;
        }
        if !taken {
            log("ladder: no significant effect lowers the held-out error; stop");
            break;
        }
    }
    Ok((steps, current, reports))
}

/// A GP's one-step residual `q[t+1] - q[t] - dq^_t` and prediction `q[t] + dq^_t`, stored at
/// row `t + 1` (NaN where the GP predicts nothing, e.g. a joint it does not model).
#[allow(clippy::type_complexity)]
fn gp_one_step(
    g: &DynamicsModel,
    table: &Table,
    data: &Prepared,
) -> Result<(Vec<[f64; N_JOINTS]>, Vec<[f64; N_JOINTS]>), String> {
    let n = data.n;
    let mut res = vec![[f64::NAN; N_JOINTS]; n];
    let mut pred = vec![[f64::NAN; N_JOINTS]; n];
    for (j, rows, mean, _) in one_step_rows(g, table)? {
        for (k, &t) in rows.iter().enumerate() {
            if t + 1 < n {
                res[t + 1][j] = (data.q[t + 1][j] - data.q[t][j]) - mean[k];
                pred[t + 1][j] = data.q[t][j] + mean[k];
            }
        }
    }
    Ok((res, pred))
}

/// Per joint, the RMS of the finite errors divided by the joint's range (Eq. 3.15); NaN for
/// a joint without any.
fn nrmse_of(err: &[[f64; N_JOINTS]], data: &Prepared) -> [f64; N_JOINTS] {
    std::array::from_fn(|j| {
        let (s, k) = err
            .iter()
            .map(|e| e[j])
            .filter(|x| x.is_finite())
            .fold((0.0, 0usize), |(s, k), x| (s + x * x, k + 1));
        if k == 0 {
            f64::NAN
        } else {
            (s / k as f64).sqrt() / data.range_of_joint(j)
        }
    })
}

/// A GP's held-out one-step NRMSE per joint and its mean squared range-normalised error per
/// block of rows (the ladder's measure for a GP).
fn gp_errors(
    g: &DynamicsModel,
    test: &Table,
    data: &Prepared,
    block: usize,
) -> Result<([f64; N_JOINTS], Vec<f64>), String> {
    let (res, _) = gp_one_step(g, test, data)?;
    let ranges: [f64; N_JOINTS] = std::array::from_fn(|j| data.range_of_joint(j));
    let mut blocks = Vec::new();
    for chunk in res.chunks_exact(block) {
        let (s, k) = chunk
            .iter()
            .flat_map(|e| e.iter().zip(&ranges).map(|(x, r)| x / r))
            .filter(|x| x.is_finite())
            .fold((0.0, 0usize), |(s, k), x| (s + x * x, k + 1));
        if k > 0 {
            blocks.push(s / k as f64);
        }
    }
    Ok((nrmse_of(&res, data), blocks))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A residual made of a known multiple of a signature, a nuisance direction and noise.
    fn case(k: f64) -> (Scoring, Vec<Vec<Vec<f64>>>) {
        let n = 2000;
        let mut rng = Rng::new(7);
        let f1: Vec<f64> = (0..n)
            .map(|i| (i as f64 * 0.013).sin() + rng.normal())
            .collect();
        let f2: Vec<f64> = (0..n).map(|i| (i as f64 * 0.031).cos()).collect();
        let nu: Vec<f64> = (0..n)
            .map(|i| (i as f64 * 0.007).cos() + rng.normal())
            .collect();
        let y: Vec<f64> = (0..n)
            .map(|i| k * f1[i] + 0.5 * nu[i] + 0.1 * rng.normal())
            .collect();
        let sc = Scoring::new((0..n).collect(), vec![y], 100, vec![vec![nu]]);
        (sc, vec![vec![f1, f2]])
    }

    #[test]
    fn size_is_the_multiple_of_the_reference_signature() {
        for k in [0.3, 1.0, 2.5] {
            let (sc, fam) = case(k);
            let c = sc.coefficient(&fam);
            assert!((c - k).abs() < 0.02 * k, "k {k}: estimated {c}");
        }
    }

    #[test]
    fn score_is_the_held_out_fraction_explained_beyond_the_nuisance() {
        // y - 0.5 nu is k f1 + noise: with k = 1 the family explains about 1 / (1 + 0.01)
        // of the variance the nuisance leaves.
        let (sc, fam) = case(1.0);
        let s = sc.score(&fam, 0);
        assert!((s - 0.99).abs() < 0.01, "score {s}");
        // Shifted far in time the family explains (almost) nothing, and the test says so.
        let (sc0, fam0) = case(0.0);
        let mut rng = Rng::new(1);
        let (s0, p0) = sc0.test(&fam0, 99, &mut rng);
        assert!(s0 < 0.01, "score without the effect {s0}");
        assert!(p0 > 0.01, "p without the effect {p0}");
        let (_, p1) = sc.test(&fam, 99, &mut rng);
        assert!(p1 <= 0.01, "p with the effect {p1}");
    }

    #[test]
    fn a_nan_score_is_no_evidence_and_an_empty_family_has_no_size() {
        let (sc, fam) = case(1.0);
        let nan_fam: Vec<Vec<Vec<f64>>> = fam
            .iter()
            .map(|f| f.iter().map(|c| vec![f64::NAN; c.len()]).collect())
            .collect();
        let mut rng = Rng::new(2);
        let (s, p) = sc.test(&nan_fam, 99, &mut rng);
        assert!(s.is_nan() && p == 1.0, "score {s}, p {p}");
        assert!(sc.coefficient(&[vec![]]).is_nan());
        assert!(sc.coefficient(&[]).is_nan());
    }

    #[test]
    fn worst_windows_of_a_slow_recording_hold_a_row_each() {
        // At 0.25 Hz a second holds no row: windows of one row, no underflow.
        // (A physics model refuses such a recording; the windows must not underflow all the
        // same: made at 100 Hz, then spaced 4 s apart.)
        let mut t = crate::data::Table::new();
        let n = 30;
        t.set_f64("t", (0..n).map(|i| i as f64 * 0.01).collect());
        for j in 0..N_JOINTS {
            t.set_f64(
                &format!("q_{j}"),
                (0..n).map(|i| (i as f64 * 0.3).sin()).collect(),
            );
        }
        for m in 0..crate::data::N_MUSCLES {
            t.set_f64(&format!("p_{m}"), vec![1.5; n]);
            t.set_f64(&format!("p_des_{m}"), vec![1.5; n]);
        }
        let mut data = Prepared::from_table(&t, 10.0).unwrap();
        data.t = (0..n).map(|i| i as f64 * 4.0).collect();
        data.dt = 4.0;
        let err: Vec<[f64; N_JOINTS]> = (0..n).map(|i| [i as f64; N_JOINTS]).collect();
        let w = worst_windows(&data, &err, (1.0f64 / 4.0).round() as usize);
        assert!(!w.is_empty());
        assert_eq!(w[0].t_start, w[0].t_end);
        assert_eq!(
            w[0].t_start,
            4.0 * (n - 1) as f64,
            "the largest error is the last row"
        );
    }

    #[test]
    fn each_joint_is_binned_by_its_own_value() {
        // q_0 rises, q_1 falls over the recording; the error of each joint is its angle. The
        // lowest quarter of each joint's own angle holds its smallest errors.
        let n = 400;
        let mut t = crate::data::Table::new();
        t.set_f64("t", (0..n).map(|i| i as f64 * 0.01).collect());
        let q0: Vec<f64> = (0..n).map(|i| i as f64 / n as f64).collect();
        let q1: Vec<f64> = (0..n).map(|i| 3.0 - i as f64 / n as f64).collect();
        t.set_f64("q_0", q0.clone());
        t.set_f64("q_1", q1.clone());
        t.set_f64("q_2", vec![0.0; n]);
        t.set_f64("q_3", vec![0.0; n]);
        for m in 0..crate::data::N_MUSCLES {
            t.set_f64(&format!("p_{m}"), vec![1.5; n]);
            t.set_f64(&format!("p_des_{m}"), vec![1.5; n]);
        }
        let data = Prepared::from_table(&t, 10.0).unwrap();
        let err: Vec<[f64; N_JOINTS]> = (0..n).map(|i| [q0[i], q1[i], 0.0, 0.0]).collect();
        let regs = regimes(&t, &data, &err);
        let angle = regs
            .iter()
            .find(|r| r.name.starts_with("joint angle"))
            .unwrap();
        let low = &angle.bins[0];
        assert!(low.rms[0] < 0.2 && low.rms[1] < 2.3, "{:?}", low.rms);
        let high = &angle.bins[3];
        assert!(high.rms[0] > 0.8 && high.rms[1] > 2.8, "{:?}", high.rms);
        // The label gives each joint's own interval.
        assert!(low.label.starts_with("1/4: [-inf, "), "{}", low.label);
        assert_eq!(low.label.matches('[').count(), N_JOINTS, "{}", low.label);
        // A quantity the joints share (elapsed time) gets one interval.
        let time = regs.iter().find(|r| r.name.starts_with("elapsed")).unwrap();
        assert_eq!(
            time.bins[0].label.matches('[').count(),
            1,
            "{}",
            time.bins[0].label
        );
    }

    #[test]
    fn every_effect_has_one_role_and_candidates_can_be_added() {
        use crate::data::features::FeatureSpec;
        use crate::physics::{parse_free, sensor_effects};
        let mut cfg = PlantConfig::preset("realistic").unwrap();
        let mut seen = 0;
        for e in EFFECTS {
            // Each default free parameter names a parameter of its own effect.
            cfg.set_enabled(e.name, true).unwrap();
            for name in e.default_free {
                assert!(name.starts_with(&format!("{}.", e.name)), "{name}");
                assert!(parse_free(&cfg, name).is_ok(), "{name}");
            }
            match e.diagnosis {
                Diagnosis::Candidate { gp_terms, strength } => {
                    seen += 1;
                    assert!(
                        !e.default_free.is_empty(),
                        "{}: nothing to calibrate",
                        e.name
                    );
                    // Its size is set by parameters the refit frees.
                    assert!(!strength.is_empty(), "{}", e.name);
                    for p in strength {
                        let full = format!("{}.{p}", e.name);
                        assert!(e.default_free.contains(&full.as_str()), "{full}");
                    }
                    if !gp_terms.is_empty() {
                        FeatureSpec::parse(&format!("s4,{gp_terms}"))
                            .unwrap_or_else(|err| panic!("{}: {gp_terms}: {err}", e.name));
                    }
                }
                Diagnosis::Sensor => assert!(e.default_free.is_empty(), "{}", e.name),
                Diagnosis::Base => assert!(e.in_ideal, "{} is in every base model", e.name),
                Diagnosis::NotDiagnosable(why) => assert!(!why.is_empty()),
            }
        }
        assert_eq!(candidates().count(), seen);
        assert_eq!(
            sensor_effects().collect::<Vec<_>>(),
            ["quantization", "pressure_noise"]
        );
    }
}
