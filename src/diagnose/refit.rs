//! Judging a candidate effect by refitting it (how `pam diagnose` decides for a physics model):
//! the training recording is split in time into a fitting part (the first 70 %) and a
//! validation part. The base model is fitted on the fitting part and refitted from its own
//! result until a refit gains less than 1 %; from there, the base and base + each candidate
//! are calibrated with the same budget per start (a candidate, its shape parameters free,
//! from its default strength and from a weak one, the better end kept), so that no
//! candidate wins by finishing the base's fit; a candidate's fit that stops above the base
//! it nests and predicts worse is not judged ([`stranded`]). Their horizon errors on the
//! validation part (predicted within the whole recording, so unobserved states carry over)
//! are compared by a Diebold-Mariano test with a HAC variance (`stats`) of the hypothesis that
//! the candidate lowers the error by more than a relevant fraction (`min_gain`), corrected
//! for testing several candidates by Holm. A held-out test recording, when given, only
//! reports. [`decide`] writes the outcome into the report, [`super::ladder::by_refit`] repeats it step by step.

use serde::Serialize;

use super::candidates::enable;
use super::{mean_of, DiagnoseError, Report};
use crate::data::{Table, N_JOINTS};
use crate::model::physics::{
    at_strength, calibrate, calibrate_from_starts, effect_starts, free_with, nrmse, nrmse_from,
    rollout, CalibrateOptions, FitReport, FreeParam, PhysicsError, PhysicsModel, Prepared, Rollout,
};
use crate::plant::config::{effect_spec, Diagnosis};
use crate::plant::PlantConfig;
use crate::stats::{diebold_mariano, holm, DmTest};

/// The refit check's default significance level. Its p-values are Holm-corrected over the
/// candidates, which holds the family-wise error at this level: on a recording with nothing
/// missing, the chance that any candidate is flagged is at most 5 % (issue 12's false-alarm
/// target). On the 52 control recordings of `results/` the smallest corrected p was 0.13.
pub const REFIT_ALPHA: f64 = 0.05;

/// Fraction of the training rows the models are fitted on; the rest validates.
pub const FIT_FRACTION: f64 = 0.7;

/// Base fits at most until the base is converged (a refit of it from its own result gains
/// less than [`BASE_TOL`] on the fitting part).
pub const MAX_BASE_FITS: usize = 4;
/// Relative fall of the fitting part's horizon NRMSE below which the base counts as
/// converged.
pub const BASE_TOL: f64 = 0.01;

/// A fitted parameter of a candidate: its size in physical units, with one standard
/// deviation.
#[derive(Debug, Clone, Serialize)]
pub struct Fitted {
    pub name: String,
    pub value: f64,
    pub std: Option<f64>,
    pub unit: String,
}

impl Fitted {
    fn of(f: &FreeParam) -> Fitted {
        Fitted {
            name: f.name(),
            value: f.value,
            std: f.std,
            unit: f.unit.clone(),
        }
    }

    /// `name value ± 2 std unit` (a 95 % interval), three significant digits.
    pub fn text(&self) -> String {
        let unit = if self.unit == "1" { "" } else { &self.unit };
        match self.std {
            Some(s) => format!(
                "{} {} ± {} {unit}",
                self.name,
                sig3(self.value),
                sig3(2.0 * s)
            ),
            None => format!("{} {} {unit}", self.name, sig3(self.value)),
        }
        .trim_end()
        .to_string()
    }
}

/// `x` with three significant digits (plain where that is short, else scientific).
pub fn sig3(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let mag = x.abs().log10().floor() as i32;
    if (-3..5).contains(&mag) {
        format!("{x:.*}", (2 - mag).max(0) as usize)
    } else {
        format!("{x:.2e}")
    }
}

/// One candidate's refit.
#[derive(Debug, Clone, Serialize)]
pub struct Refit {
    pub effect: String,
    /// Validation horizon NRMSE per joint, and the base's on the same rows.
    pub nrmse: [f64; N_JOINTS],
    /// Relative fall of the validation mean squared error against the base (0.2: 20 %).
    pub gain: f64,
    /// Diebold-Mariano test that the candidate lowers the validation error at all.
    pub test: DmTest,
    /// Diebold-Mariano test that it lowers it by more than `min_gain`: the decision's.
    pub test_relevant: DmTest,
    /// `test_relevant`'s p-value after Holm's correction over the candidates.
    pub p_holm: f64,
    pub significant: bool,
    /// The effect's own fitted parameters (its size and shape).
    pub params: Vec<Fitted>,
    /// Horizon NRMSE per joint on the fitting part, where its fit ended (the base's is
    /// [`RefitReport::base_fit_nrmse`]).
    pub fit_nrmse: [f64; N_JOINTS],
    /// Held-out test NRMSE per joint (when a test recording is given).
    pub test_nrmse: Option<[f64; N_JOINTS]>,
}

/// The best significant candidate against the next one: two effects that explain the
/// same misfit (joint friction and braid hysteresis both resist a reversal) are told apart
/// only if the first's validation error is lower than the second's beyond chance.
#[derive(Debug, Clone, Serialize)]
pub struct RunnerUp {
    pub effect: String,
    pub gain: f64,
    /// Diebold-Mariano test that the first candidate predicts better than this one.
    pub test: DmTest,
    /// Whether it does at `alpha`: if not, the data do not say which of the two is missing.
    pub told_apart: bool,
    /// Set when the candidate with the larger gain is this one, put second because its fit
    /// ended where its form is the first's (its [`crate::plant::config::Limit`]): why.
    pub named_instead: Option<String>,
}

/// The refit check of every candidate.
#[derive(Debug, Clone, Serialize)]
pub struct RefitReport {
    pub fit_rows: usize,
    pub validation_rows: usize,
    pub alpha: f64,
    /// The smallest relative fall of the validation error a candidate must beat.
    pub min_gain: f64,
    /// Fits of the base until it was converged, and whether it was.
    pub base_fits: usize,
    pub base_converged: bool,
    /// Starts the model was calibrated from (`pam calibrate --starts`): 1 for one start or a
    /// model from before starts were recorded, 0 for a model without a fit report. The base
    /// is refitted from the model's values alone, so a one-start base that stopped far from
    /// its best fit would let every candidate gain by finishing it.
    pub base_starts: usize,
    /// The base refitted with the candidates' budget: validation and test NRMSE, and the
    /// horizon NRMSE on the fitting part where its fit ended.
    pub base_nrmse: [f64; N_JOINTS],
    pub base_fit_nrmse: [f64; N_JOINTS],
    pub base_test_nrmse: Option<[f64; N_JOINTS]>,
    /// Base parameters at a bound of their range or not determined by the data (their
    /// uncertainty as wide as the prior's): what a better fit would need.
    pub base_weak: Vec<String>,
    pub candidates: Vec<Refit>,
    /// With two or more significant candidates: the second against the first, on the same
    /// validation rows (whether the first predicts better than the second at all).
    pub runner_up: Option<RunnerUp>,
    /// Candidates whose fit failed (effect, why): never significant, counted as p = 1 in
    /// the Holm correction. A fit that ended stranded ([`stranded`]) is one of them.
    pub failed: Vec<(String, String)>,
}

impl RefitReport {
    pub fn significant(&self) -> impl Iterator<Item = &Refit> {
        self.candidates.iter().filter(|c| c.significant)
    }
}

/// Per row, the mean over joints of the squared range-normalised horizon error (NaN where
/// no prediction exists).
fn row_losses(data: &Prepared, r: &Rollout) -> Vec<f64> {
    let ranges: [f64; N_JOINTS] = std::array::from_fn(|j| data.range_of_joint(j));
    (0..data.n)
        .map(|i| {
            if !r.valid[i] {
                return f64::NAN;
            }
            (0..N_JOINTS)
                .map(|j| ((data.q[i][j] - r.q[i][j]) / ranges[j]).powi(2))
                .sum::<f64>()
                / N_JOINTS as f64
        })
        .collect()
}

/// A fit: the configuration, its free parameters with values and uncertainties, the report.
pub(super) type Fit = (PlantConfig, Vec<FreeParam>, FitReport);

/// Calibrates `cfg` on `data` with `budget`: the model's free parameters (at `cfg`'s values)
/// and, with `extra`, that effect switched on with its default free parameters.
pub(super) fn fit(
    cfg: &PlantConfig,
    model: &PhysicsModel,
    extra: Option<&str>,
    data: &Prepared,
    budget: &CalibrateOptions,
) -> Result<Fit, PhysicsError> {
    let mut cfg = cfg.clone();
    let mut free: Vec<_> = model
        .free
        .iter()
        .map(|f| {
            let mut f = f.clone();
            f.value = crate::model::physics::get_param(&cfg, &f);
            f
        })
        .collect();
    if let Some(e) = extra {
        // From the effect's default strength and from a weak one, the better end kept.
        enable(&mut cfg, e);
        free = free_with(&cfg, &free, e);
        let starts = effect_starts(&cfg, &[e]);
        return calibrate_from_starts(&starts, &mut free, |c, f| {
            calibrate(c, data, f, budget, |_, _| {})
        })
        .map(|(c, r, _)| (c, free, r));
    }
    calibrate(&cfg, data, &mut free, budget, |_, _| {}).map(|(c, r)| (c, free, r))
}

/// How far (relative) a candidate's fitting-part error may end above the base's before its
/// fit counts as stranded ([`stranded`]).
pub const STRANDED_TOL: f64 = 0.01;

/// Why a candidate's fit is not judged although it ran: it nests the base (`nests`: at zero
/// strength it predicts the fitting part as the base's start does, and its base parameters
/// start there too), so with the same budget it can reach at least the base's fitting
/// error. Ending above it by more than [`STRANDED_TOL`] (`fit`, `base`: the mean horizon
/// NRMSE on the fitting part) and predicting the validation split no better than the base
/// (`gain` <= 0) means the optimiser stopped short from every start, e.g. at a friction the
/// arm does not have, whose kinks leave no descent direction; its validation error would
/// measure that, not the effect. A fit that gains on the validation split is judged by the
/// test wherever it ended (the NRMSE is not the Huber-weighted objective the fit
/// minimises, and a drift that grows over the recording may show only after the fitting
/// part), so the rule never takes away a candidate the test could find significant. `None`
/// for a fit that reached the base, gains, or does not nest it (`two_link` at zero moment
/// still couples the joints).
pub fn stranded(fit: f64, base: f64, nests: bool, gain: f64, horizon: usize) -> Option<Stranded> {
    (nests && fit > base * (1.0 + STRANDED_TOL) && (gain <= 0.0 || gain.is_nan())).then_some(
        Stranded {
            fit,
            base,
            gain,
            horizon,
        },
    )
}

/// A candidate's fit that [`stranded`] sets aside.
#[derive(Debug, thiserror::Error)]
#[error(
    "its fit stopped above the base it nests on the fitting part ({horizon}-step NRMSE \
     {fit:.3e} against {base:.3e}) from every start and predicts the validation rows worse \
     than the base (gain {:.1} %): a fit that failed, not a measurement of the effect",
    100.0 * .gain
)]
pub struct Stranded {
    pub fit: f64,
    pub base: f64,
    pub gain: f64,
    pub horizon: usize,
}

/// Base parameters a better fit needs: at a bound of their range, or as uncertain as their
/// prior (the data do not determine them).
fn weak_parameters(free: &[FreeParam], prior: Option<f64>) -> Vec<String> {
    let mut out = Vec::new();
    for f in free {
        let span = (f.max - f.min).abs();
        if span.is_finite() && span > 0.0 {
            let at = |b: f64| (f.value - b).abs() <= 1e-6 * span;
            if at(f.min) || at(f.max) {
                out.push(format!(
                    "{} at its {} bound {}",
                    f.name(),
                    if at(f.min) { "lower" } else { "upper" },
                    if at(f.min) { f.min } else { f.max }
                ));
                continue;
            }
        }
        if let (Some(s), Some(sig)) = (f.std, prior) {
            if s >= 0.8 * sig * f.value.abs() && f.value != 0.0 {
                out.push(format!(
                    "{} undetermined ({:.3} ± {:.2} {})",
                    f.name(),
                    f.value,
                    2.0 * s,
                    f.unit
                ));
            }
        }
    }
    out
}

/// The candidate effects `model` lacks, in the effect table's order: what a refit check tests.
pub fn missing(model: &PhysicsModel) -> Vec<&'static str> {
    let have = model.effects();
    super::candidates()
        .filter(|c| !have.iter().any(|e| e == c))
        .collect()
}

/// Refits `candidates` (effects the model lacks) on `train` and tests each against the base
/// on its validation split; `test`, if given, reports every model's held-out NRMSE.
/// `progress(done, total, what)` is called before each fit.
#[allow(clippy::too_many_arguments)]
pub fn refit_check(
    model: &PhysicsModel,
    train: &Table,
    test: Option<&Table>,
    candidates: &[&str],
    alpha: f64,
    min_gain: f64,
    budget: &CalibrateOptions,
    progress: &mut (dyn FnMut(usize, usize, &str) + Send),
) -> Result<RefitReport, DiagnoseError> {
    let n = train.nrows();
    let cut = (n as f64 * FIT_FRACTION).round() as usize;
    let (fit_t, val_t) = (
        train.take_rows(&(0..cut).collect::<Vec<_>>()),
        train.take_rows(&(cut..n).collect::<Vec<_>>()),
    );
    let fit_d =
        Prepared::from_table(&fit_t, model.cutoff_hz).map_err(|error| DiagnoseError::Split {
            part: "first",
            percent: FIT_FRACTION * 100.0,
            error,
        })?;
    // The validation part is predicted within the whole recording, so that the unobserved
    // states (temperatures, braid states, slack) arrive there as they are, not reset.
    Prepared::from_table(&val_t, model.cutoff_hz).map_err(|error| DiagnoseError::Split {
        part: "last",
        percent: (1.0 - FIT_FRACTION) * 100.0,
        error,
    })?;
    let all_d = Prepared::from_table(train, model.cutoff_hz)?;
    let test_d = test
        .map(|t| Prepared::from_table(t, model.cutoff_hz))
        .transpose()?;
    let h = model.horizon.max(1);
    let total = candidates.len() + 2;
    // The base fitted on the fitting part, then refitted from its own result until a refit
    // gains less than BASE_TOL: the start every model shares. The last refit, with the
    // candidates' budget from that start, is the reference.
    progress(0, total, "base");
    let mut start = fit(&model.config()?, model, None, &fit_d, budget)?;
    let mut fits = 1;
    let (base, converged) = loop {
        progress(fits.min(total - 1), total, "base (refit)");
        let next = fit(&start.0, model, None, &fit_d, budget)?;
        fits += 1;
        let gain = 1.0 - mean_of(&next.2.nrmse_horizon) / mean_of(&start.2.nrmse_horizon);
        if gain < BASE_TOL {
            break (next, true);
        }
        if fits >= MAX_BASE_FITS {
            break (next, false);
        }
        start = next;
    };
    let evaluate = |c: &PlantConfig| {
        let r = rollout(c, &all_d, Some(h));
        let t = test_d.as_ref().map(|d| nrmse(d, &rollout(c, d, Some(h))));
        (
            nrmse_from(&all_d, &r, cut),
            row_losses(&all_d, &r)[cut..].to_vec(),
            t,
        )
    };
    let (base_nrmse, base_loss, base_test) = evaluate(&base.0);
    let base_mse: f64 = mean_finite(&base_loss);
    // A candidate nests the base where at zero strength it predicts the fitting part as the
    // start does (bit for bit up to rounding).
    let start_fit = nrmse(&fit_d, &rollout(&start.0, &fit_d, Some(h)));
    let nests = |e: &str| {
        let mut zero = start.0.clone();
        enable(&mut zero, e);
        let z = nrmse(
            &fit_d,
            &rollout(&at_strength(&zero, e, 0.0), &fit_d, Some(h)),
        );
        (0..N_JOINTS).all(|j| (z[j] - start_fit[j]).abs() <= 1e-9 * start_fit[j].abs())
    };
    // The candidates side by side, one per core, taken in order; each fit is the one it
    // makes alone, bit for bit, and the results are gathered in the candidates' order.
    let shown = std::sync::Mutex::new(&mut *progress);
    let start_cfg = &start.0;
    let slots = crate::par::map(candidates.to_vec(), crate::par::cores(), |k, e| {
        if let Ok(mut show) = shown.lock() {
            show(2 + k, total, e);
        }
        let fitted = fit(start_cfg, model, Some(e), &fit_d, budget).map_err(DiagnoseError::from);
        fitted.and_then(|(cfg, free, rep)| {
            let (v, loss, t) = evaluate(&cfg);
            let gain = 1.0 - mean_finite(&loss) / base_mse;
            let (on_fit, base_fit) = (mean_of(&rep.nrmse_horizon), mean_of(&base.2.nrmse_horizon));
            if let Some(why) = stranded(on_fit, base_fit, nests(e), gain, h) {
                return Err(DiagnoseError::from(why));
            }
            Ok((free, v, loss, t, rep.nrmse_horizon))
        })
    });
    let mut out = Vec::new();
    let mut losses = Vec::new();
    let mut failed = Vec::new();
    for (got, &e) in slots.into_iter().zip(candidates) {
        // A candidate whose fit fails (e.g. its rollout diverges) is reported as such; the
        // others are still judged.
        let (free, v, loss, t, on_fit) = match got {
            Ok(f) => f,
            Err(why) => {
                failed.push((e.to_string(), why.to_string()));
                continue;
            }
        };
        let d: Vec<f64> = base_loss.iter().zip(&loss).map(|(a, b)| a - b).collect();
        // Relevance: the candidate's loss against the base's less `min_gain` of it.
        let dr: Vec<f64> = base_loss
            .iter()
            .zip(&loss)
            .map(|(a, b)| a * (1.0 - min_gain) - b)
            .collect();
        out.push(Refit {
            effect: e.to_string(),
            nrmse: v,
            gain: 1.0 - mean_finite(&loss) / base_mse,
            test: diebold_mariano(&d, h),
            test_relevant: diebold_mariano(&dr, h),
            p_holm: 1.0,
            significant: false,
            params: free
                .iter()
                .filter(|f| f.effect == e)
                .map(Fitted::of)
                .collect(),
            fit_nrmse: on_fit,
            test_nrmse: t,
        });
        losses.push(loss);
    }
    progress(total, total, "done");
    let mut ps: Vec<f64> = out.iter().map(|r| r.test_relevant.p).collect();
    ps.extend(failed.iter().map(|_| 1.0));
    let adjusted = holm(&ps);
    for (r, p) in out.iter_mut().zip(adjusted) {
        r.p_holm = p;
        r.significant = p <= alpha && r.gain > min_gain;
    }
    let (out, runner_up) = rank(out, &losses, h, alpha);
    Ok(RefitReport {
        fit_rows: fit_d.n,
        validation_rows: n - cut,
        alpha,
        min_gain,
        base_fits: fits,
        base_converged: converged,
        base_starts: model.fit.as_ref().map_or(0, |f| f.starts.len().max(1)),
        base_nrmse,
        base_fit_nrmse: base.2.nrmse_horizon,
        base_test_nrmse: base_test,
        base_weak: weak_parameters(&base.1, budget.prior),
        candidates: out,
        runner_up,
        failed,
    })
}

/// The candidates ordered significant first, then by gain, and the best significant one
/// tested against the next at `alpha` (`losses[k]`: candidate k's validation loss per row).
/// When the two are not told apart and the first's fit ended at its [`Limit`], where its
/// form is the second's (braid hysteresis with no length scale is a Coulomb friction), the
/// second is named: its form holds inside its range, the first's only at an edge of it.
fn rank(
    out: Vec<Refit>,
    losses: &[Vec<f64>],
    h: usize,
    alpha: f64,
) -> (Vec<Refit>, Option<RunnerUp>) {
    let mut order: Vec<usize> = (0..out.len()).collect();
    order.sort_by(|&a, &b| {
        let (a, b) = (&out[a], &out[b]);
        b.significant
            .cmp(&a.significant)
            .then(b.gain.total_cmp(&a.gain))
    });
    // Diebold-Mariano test that candidate `i` predicts better than `k`.
    let versus = |i: usize, k: usize| {
        let d: Vec<f64> = losses[k]
            .iter()
            .zip(&losses[i])
            .map(|(a, b)| a - b)
            .collect();
        diebold_mariano(&d, h)
    };
    let runner_up = match order[..] {
        [i, k, ..] if out[i].significant && out[k].significant => {
            let mut test = versus(i, k);
            let mut limit = None;
            if test.p > alpha {
                if let Some(why) = at_limit(&out[i], &out[k].effect) {
                    order.swap(0, 1);
                    test = versus(k, i);
                    limit = Some(why);
                }
            }
            let second = &out[order[1]];
            Some(RunnerUp {
                effect: second.effect.clone(),
                gain: second.gain,
                told_apart: test.p <= alpha,
                test,
                named_instead: limit,
            })
        }
        _ => None,
    };
    let mut slots: Vec<Option<Refit>> = out.into_iter().map(Some).collect();
    let out = order.iter().filter_map(|&i| slots[i].take()).collect();
    (out, runner_up)
}

/// Why `c`'s fit says as much for `other` as for itself: it ended at the bound of its
/// effect's [`Limit`] that becomes `other` (within a millionth of the range, as a bound is
/// told in [`weak_parameters`]).
fn at_limit(c: &Refit, other: &str) -> Option<String> {
    let spec = effect_spec(&c.effect)?;
    let Diagnosis::Candidate { limit: Some(l), .. } = spec.diagnosis else {
        return None;
    };
    let range = spec.params.iter().find(|p| p.name == l.param)?;
    let bound = if l.at_min { range.min } else { range.max };
    let name = format!("{}.{}", c.effect, l.param);
    let fitted = c.params.iter().find(|f| f.name == name)?;
    let at = (fitted.value - bound).abs() <= 1e-6 * (range.max - range.min).abs();
    (l.becomes == other && at).then(|| {
        format!(
            "{}'s fit ended at the {} bound of {name} ({bound} {}), where {}; {other}, not \
             told apart from it, is named",
            c.effect,
            if l.at_min { "lower" } else { "upper" },
            range.unit,
            l.why
        )
    })
}

fn mean_finite(v: &[f64]) -> f64 {
    let (s, k) = v
        .iter()
        .filter(|x| x.is_finite())
        .fold((0.0, 0usize), |(s, k), x| (s + x, k + 1));
    if k == 0 {
        f64::NAN
    } else {
        s / k as f64
    }
}

/// What the refit decides, written into the screen's report (the screen only ordered the
/// candidates): the first significant candidate of the ranking is the one named (the
/// largest gain, unless it gave way to the form it became at its limit); a refitted
/// candidate's score, p and size become its gain, Holm-corrected p and fitted parameters.
/// When nothing is significant but the residual is still structured (the screen's
/// missing-state) or the base fit did not converge, the report says the base misfits, and
/// which parameters or data would help, instead of naming an effect.
pub fn decide(rep: &mut Report, refit: &RefitReport) {
    // The missing effect is the first significant candidate of the ranking; another that
    // is significant alone may be the same misfit seen through another effect, which only a
    // refit with the first added can tell (the ladder does that), so it is not flagged here.
    let first = refit.significant().next().map(|c| c.effect.clone());
    let structured = rep
        .effects
        .iter()
        .find(|e| e.name == "missing-state" && e.significant)
        .map(|e| e.score);
    // When the next significant candidate predicts the validation rows about as well, the
    // data do not tell the two apart: the named one says so.
    let tie = refit.runner_up.as_ref().filter(|r| !r.told_apart).map(|r| {
        format!(
            "{} explains {} (validation gain {:.3}; that {} predicts better: p \
                 {:.2}): these data do not tell the two apart{}; diagnose again after adding \
                 {} (or use --ladder) to see whether the other is still missing, or record \
                 motions that excite them differently; ",
            r.effect,
            if r.named_instead.is_some() {
                "as much"
            } else {
                "nearly as much"
            },
            r.gain,
            first.as_deref().unwrap_or("-"),
            r.test.p,
            r.named_instead
                .as_ref()
                .map_or(String::new(), |w| format!(", and {w}")),
            first.as_deref().unwrap_or("-"),
        )
    });
    // A refitted candidate's score is its validation gain, its p the decision's, its size
    // the fitted parameters; the screen's numbers move to its note.
    for e in &mut rep.effects {
        e.significant = first.as_deref() == Some(e.name.as_str());
        if let Some(c) = refit.candidates.iter().find(|c| c.effect == e.name) {
            let also = c.significant && !e.significant;
            e.note = Some(format!(
                "{}screen: signature explains {:.3} (p {})",
                if e.significant && tie.is_some() {
                    tie.clone().unwrap_or_default()
                } else if also {
                    format!(
                        "also significant alone: diagnose again after adding {} (or use \
                         --ladder) to see whether it is still missing; ",
                        first.as_deref().unwrap_or("-")
                    )
                } else {
                    String::new()
                },
                e.score,
                e.p_value.map_or("-".into(), |p| format!("{p:.3}"))
            ));
            e.estimate = c.params.iter().map(|f| (f.name.clone(), f.value)).collect();
            e.screen = Some((e.score, e.p_value));
            e.score = c.gain;
            e.p_value = Some(c.p_holm);
        } else if let Some((_, why)) = refit.failed.iter().find(|(f, _)| *f == e.name) {
            e.note = Some(format!(
                "refit not judged: {why}; screen: signature explains {:.3}",
                e.score
            ));
        } else if e.name == "missing-state" {
            e.significant = false;
        }
    }
    // Significant ones first, then the other refitted candidates, each by gain, then what
    // was not refitted, in the screen's order (a stable sort).
    let refitted = |name: &str| refit.candidates.iter().any(|c| c.effect == name);
    rep.effects.sort_by(|a, b| {
        let key = |e: &super::Effect| (e.significant, refitted(&e.name));
        let (ka, kb) = (key(a), key(b));
        kb.cmp(&ka).then(if ka.1 && kb.1 {
            b.score.total_cmp(&a.score)
        } else {
            std::cmp::Ordering::Equal
        })
    });
    rep.decided_by = "refit".into();
    let none = refit.significant().next().is_none();
    let mut why = Vec::new();
    if !refit.base_converged {
        why.push(format!(
            "the base fit still improved after {} refits",
            refit.base_fits
        ));
    }
    if let (true, Some(score)) = (none, structured) {
        why.push(format!(
            "the residual is structured (its own past predicts {:.0} % of it on held-out \
             blocks) and no candidate effect explains it",
            100.0 * score
        ));
    }
    rep.base_misfit = (!why.is_empty()).then(|| {
        let mut s = format!(
            "the base model does not fit these data: {}.",
            why.join("; ")
        );
        s += " What would help: ";
        let mut help = Vec::new();
        if !refit.base_weak.is_empty() {
            help.push(format!(
                "parameters the data leave at a bound or undetermined ({}): free, widen or \
                 fix them at measured values",
                refit.base_weak.join(", ")
            ));
        }
        help.push(
            "a longer or richer recording (velocity reversals on every joint, large and \
             small pressure steps, slow and fast motions)"
                .into(),
        );
        help.push("a model with the missing state (pam fit-gp with lagged states)".into());
        s += &help.join("; ");
        s
    });
}

/// A physics model's screen without a refit (`--no-refit`): the candidates stay ordered by
/// their signatures and none is significant, for the screen does not decide.
pub fn undecided(rep: &mut Report) {
    for e in &mut rep.effects {
        e.significant = false;
    }
    rep.decided_by = "none".into();
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refit(effect: &str, gain: f64, significant: bool) -> Refit {
        let t = diebold_mariano(&[0.0, 0.0], 1);
        Refit {
            effect: effect.into(),
            nrmse: [0.0; N_JOINTS],
            gain,
            test: t,
            test_relevant: t,
            p_holm: 0.0,
            significant,
            params: Vec::new(),
            fit_nrmse: [0.0; N_JOINTS],
            test_nrmse: None,
        }
    }

    #[test]
    fn a_hysteresis_without_length_is_named_as_the_friction_it_is_when_not_told_apart() {
        let n = 2000;
        let mut rng = crate::rng::Rng::new(5);
        let wave: Vec<f64> = (0..n).map(|i| 1.0 + (i as f64 / 50.0).sin()).collect();
        let mut noisy = |scale: f64| -> Vec<f64> {
            wave.iter()
                .map(|w| w * scale + 0.05 * rng.normal())
                .collect()
        };
        let (hy, fr, much_better) = (noisy(0.700), noisy(0.701), noisy(0.3));
        let hysteresis = |length_mm: f64, gain: f64| {
            let mut r = refit("hysteresis", gain, true);
            r.params = vec![Fitted {
                name: "hysteresis.length_scale".into(),
                value: length_mm,
                std: None,
                unit: "mm".into(),
            }];
            r
        };
        let named = |out: Vec<Refit>, l: &[Vec<f64>]| {
            let (ranked, up) = rank(out, l, 25, 0.01);
            (ranked[0].effect.clone(), up.unwrap())
        };
        // At its lower bound (0.01 mm) and not told apart: friction is named, and why.
        let (first, up) = named(
            vec![hysteresis(0.01, 0.30), refit("friction", 0.29, true)],
            &[hy.clone(), fr.clone()],
        );
        assert_eq!(first, "friction");
        assert_eq!(up.effect, "hysteresis");
        assert!(!up.told_apart, "{:?}", up.test);
        let why = up.named_instead.expect("says why");
        assert!(
            why.contains("lower bound of hysteresis.length_scale (0.01 mm)"),
            "{why}"
        );
        // The test is the other way round now: friction against hysteresis.
        assert!(up.test.mean < 0.0, "{:?}", up.test);
        // With a length scale inside its range it is a hysteresis loop: named as fitted.
        let (first, up) = named(
            vec![hysteresis(0.9, 0.30), refit("friction", 0.29, true)],
            &[hy.clone(), fr.clone()],
        );
        assert_eq!((first.as_str(), up.named_instead), ("hysteresis", None));
        // At the bound but clearly better than friction: the data tell them apart.
        let (first, up) = named(
            vec![hysteresis(0.01, 0.70), refit("friction", 0.29, true)],
            &[much_better, fr.clone()],
        );
        assert_eq!(first, "hysteresis");
        assert!(up.told_apart && up.named_instead.is_none());
        // At the bound, not told apart from a candidate it does not become: as fitted.
        let (first, up) = named(
            vec![hysteresis(0.01, 0.30), refit("delay", 0.29, true)],
            &[hy, fr],
        );
        assert_eq!((first.as_str(), up.named_instead), ("hysteresis", None));
    }

    use crate::control::record_random as record;

    #[test]
    fn every_candidate_but_two_link_at_zero_strength_is_the_model_without_it() {
        // What `stranded` rests on, checked by rollouts rather than by reading the equations.
        // (`slack` at zero play still limits how fast an unloaded muscle shortens; on these
        // slow motions no muscle reaches that speed, on faster ones `refit_check`'s own
        // rollout finds that it does not nest.)
        let ideal = PlantConfig::preset("ideal").unwrap();
        let data = Prepared::from_table(&record(&ideal, 6.0, 2), 10.0).unwrap();
        for e in super::super::candidates() {
            // The ideal arm without the effect (it has viscous damping), and with it.
            let mut base = ideal.clone();
            base.effects.get_mut(e).unwrap().enabled = false;
            let without = nrmse(&data, &rollout(&base, &data, Some(25)));
            let mut on = base.clone();
            enable(&mut on, e);
            let at = |f: f64| nrmse(&data, &rollout(&at_strength(&on, e, f), &data, Some(25)));
            let zero = at(0.0);
            if e == "two_link" {
                assert!(
                    zero != without,
                    "two_link at zero moment still couples the joints"
                );
            } else {
                assert_eq!(zero, without, "{e} at zero strength");
            }
            // Not because the strength does nothing: at full strength each one moves the
            // prediction.
            assert!(at(1.0) != without, "{e} at full strength");
        }
    }

    #[test]
    fn a_fit_stranded_above_the_base_it_nests_is_not_judged() {
        // No iterations: every fit ends at its start. Friction at its default strength (and at
        // a fifth of it) on an arm without friction ends above the base it nests; two_link
        // does not nest the base, so its fit is judged wherever it ended.
        let base = PlantConfig::preset("ideal").unwrap();
        let free = crate::model::physics::parse_free(&base, "viscous.damping").unwrap();
        let model = PhysicsModel::new(&base, free, 10.0, 25);
        let budget = CalibrateOptions {
            max_iter: 0,
            ..CalibrateOptions::default()
        };
        let check = |train: &Table| {
            refit_check(
                &model,
                train,
                None,
                &["friction", "two_link"],
                0.01,
                0.05,
                &budget,
                &mut |_, _, _| {},
            )
            .unwrap()
        };
        let r = check(&record(&base, 12.0, 4));
        let judged: Vec<&str> = r.candidates.iter().map(|c| c.effect.as_str()).collect();
        assert_eq!(judged, ["two_link"], "{:?}", r.failed);
        assert_eq!(r.failed.len(), 1);
        assert_eq!(r.failed[0].0, "friction");
        assert!(
            r.failed[0].1.contains("stopped above the base it nests"),
            "{}",
            r.failed[0].1
        );
        // The rule itself: above the base it nests and no better on validation; a fit that
        // gains there is left to the test, one within the tolerance or not nesting too.
        assert!(stranded(1.1, 1.0, true, -0.2, 25).is_some());
        assert!(stranded(1.1, 1.0, true, 0.0, 25).is_some());
        assert!(stranded(1.1, 1.0, true, f64::NAN, 25).is_some());
        assert!(stranded(1.1, 1.0, true, 0.1, 25).is_none());
        assert!(stranded(1.005, 1.0, true, -0.2, 25).is_none());
        assert!(stranded(1.1, 1.0, false, -0.2, 25).is_none());
        // Counted in Holm's family: two_link's p is corrected for two tests.
        let c = &r.candidates[0];
        let holm2 = (2.0 * c.test_relevant.p).min(1.0);
        assert!((c.p_holm - holm2).abs() < 1e-12, "{c:?}");
        // On an arm with the friction the candidate starts from, its fit ends below the base
        // and is judged.
        let mut rough = base.clone();
        enable(&mut rough, "friction");
        let r = check(&record(&rough, 12.0, 4));
        assert!(r.failed.is_empty(), "{:?}", r.failed);
        let f = r
            .candidates
            .iter()
            .find(|c| c.effect == "friction")
            .unwrap();
        assert!(mean_of(&f.fit_nrmse) < mean_of(&r.base_fit_nrmse), "{f:?}");
    }

    #[test]
    fn the_named_candidate_is_tested_against_the_next_significant_one() {
        let n = 2000;
        // Row losses: a common slow wave (autocorrelated), one candidate's a little and one
        // much lower, plus noise from a fixed sequence.
        let mut rng = crate::rng::Rng::new(3);
        let wave: Vec<f64> = (0..n).map(|i| 1.0 + (i as f64 / 50.0).sin()).collect();
        let noisy = |scale: f64, rng: &mut crate::rng::Rng| -> Vec<f64> {
            wave.iter()
                .map(|w| w * scale + 0.05 * rng.normal())
                .collect()
        };
        let (a, b, c) = (
            noisy(0.700, &mut rng),
            noisy(0.701, &mut rng),
            noisy(0.95, &mut rng),
        );
        // Listed out of order; `c` is not significant.
        let out = vec![
            refit("c", 0.05, false),
            refit("b", 0.29, true),
            refit("a", 0.30, true),
        ];
        let (ranked, up) = rank(out, &[c.clone(), b.clone(), a.clone()], 25, 0.01);
        let names: Vec<&str> = ranked.iter().map(|r| r.effect.as_str()).collect();
        assert_eq!(names, ["a", "b", "c"]);
        let up = up.expect("two significant candidates");
        assert_eq!(up.effect, "b");
        // `a` and `b` differ by 0.1 % of the loss, well within the noise: not told apart.
        assert!(up.test.p > 0.05 && !up.told_apart, "{:?}", up.test);
        // Against a clearly worse second, the first wins.
        let out = vec![refit("a", 0.30, true), refit("c", 0.05, true)];
        let (_, up) = rank(out, &[a.clone(), noisy(0.95, &mut rng)], 25, 0.01);
        let up = up.unwrap();
        assert!(up.test.p < 1e-3 && up.told_apart, "{:?}", up.test);
        // One significant candidate: nothing to compare.
        let out = vec![refit("a", 0.30, true), refit("c", 0.05, false)];
        assert!(rank(out, &[a, c], 25, 0.01).1.is_none());
    }
}
