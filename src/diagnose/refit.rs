//! Judging a candidate effect by refitting it (the check `pam diagnose --refit` reports):
//! the training recording is split in time into a fitting part (the first 70 %) and a
//! validation part; the base model and base + each candidate are calibrated on the fitting
//! part with the same budget, from the same start (the base's own fit, so that no candidate
//! wins by finishing the base's fit); their horizon errors are compared on the validation
//! part by a Diebold-Mariano test with a HAC variance (`stats`), corrected for testing
//! several candidates by Holm. A held-out test recording, when given, only reports.

use serde::Serialize;

use super::enable;
use crate::data::{Table, N_JOINTS};
use crate::physics::{
    calibrate, default_free_of, nrmse, rollout, CalibrateOptions, PhysicsModel, Prepared, Rollout,
};
use crate::plant::PlantConfig;
use crate::stats::{diebold_mariano, holm, DmTest};

/// Fraction of the training rows the models are fitted on; the rest validates.
pub const FIT_FRACTION: f64 = 0.7;

/// One candidate's refit.
#[derive(Debug, Clone, Serialize)]
pub struct Refit {
    pub effect: String,
    /// Validation horizon NRMSE per joint, and the base's on the same rows.
    pub nrmse: [f64; N_JOINTS],
    /// Relative fall of the validation mean squared error against the base (0.2: 20 %).
    pub gain: f64,
    pub test: DmTest,
    /// The Diebold-Mariano p-value after Holm's correction over the candidates.
    pub p_holm: f64,
    pub significant: bool,
    /// Held-out test NRMSE per joint (when a test recording is given).
    pub test_nrmse: Option<[f64; N_JOINTS]>,
}

/// The refit check of every candidate.
#[derive(Debug, Clone, Serialize)]
pub struct RefitReport {
    pub fit_rows: usize,
    pub validation_rows: usize,
    pub alpha: f64,
    /// The base refitted with the candidates' budget: validation and test NRMSE.
    pub base_nrmse: [f64; N_JOINTS],
    pub base_test_nrmse: Option<[f64; N_JOINTS]>,
    pub candidates: Vec<Refit>,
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

/// Calibrates `cfg` on `data` with `budget`: the model's free parameters (at `cfg`'s values)
/// and, with `extra`, that effect switched on with its default free parameters.
fn fit(
    cfg: &PlantConfig,
    model: &PhysicsModel,
    extra: Option<&str>,
    data: &Prepared,
    budget: &CalibrateOptions,
) -> Result<PlantConfig, String> {
    let mut cfg = cfg.clone();
    let mut free: Vec<_> = model
        .free
        .iter()
        .map(|f| {
            let mut f = f.clone();
            f.value = crate::physics::get_param(&cfg, &f);
            f
        })
        .collect();
    if let Some(e) = extra {
        enable(&mut cfg, e);
        free.extend(default_free_of(&cfg, e));
    }
    calibrate(&cfg, data, &mut free, budget, |_, _| {}).map(|(c, _)| c)
}

/// Refits `candidates` (effects the model lacks) on `train` and tests each against the base
/// on its validation split; `test`, if given, reports every model's held-out NRMSE.
pub fn refit_check(
    model: &PhysicsModel,
    train: &Table,
    test: Option<&Table>,
    candidates: &[&str],
    alpha: f64,
    budget: &CalibrateOptions,
) -> Result<RefitReport, String> {
    let n = train.nrows();
    let cut = (n as f64 * FIT_FRACTION).round() as usize;
    let (fit_t, val_t) = (
        train.take_rows(&(0..cut).collect::<Vec<_>>()),
        train.take_rows(&(cut..n).collect::<Vec<_>>()),
    );
    let fit_d = Prepared::from_table(&fit_t, model.cutoff_hz)
        .map_err(|e| format!("its first {:.0} %: {e}", FIT_FRACTION * 100.0))?;
    let val_d = Prepared::from_table(&val_t, model.cutoff_hz)
        .map_err(|e| format!("its last {:.0} %: {e}", (1.0 - FIT_FRACTION) * 100.0))?;
    let test_d = test
        .map(|t| Prepared::from_table(t, model.cutoff_hz))
        .transpose()?;
    let h = model.horizon.max(1);
    // The start every model shares: the base fitted on the fitting part.
    let start = fit(&model.config()?, model, None, &fit_d, budget)?;
    let evaluate = |c: &PlantConfig| {
        let r = rollout(c, &val_d, Some(h));
        let t = test_d.as_ref().map(|d| nrmse(d, &rollout(c, d, Some(h))));
        (nrmse(&val_d, &r), row_losses(&val_d, &r), t)
    };
    let base = fit(&start, model, None, &fit_d, budget)?;
    let (base_nrmse, base_loss, base_test) = evaluate(&base);
    let base_mse: f64 = mean_finite(&base_loss);
    let mut out = Vec::new();
    for &e in candidates {
        let cand = fit(&start, model, Some(e), &fit_d, budget)?;
        let (v, loss, t) = evaluate(&cand);
        let d: Vec<f64> = base_loss.iter().zip(&loss).map(|(a, b)| a - b).collect();
        out.push(Refit {
            effect: e.to_string(),
            nrmse: v,
            gain: 1.0 - mean_finite(&loss) / base_mse,
            test: diebold_mariano(&d, h),
            p_holm: 1.0,
            significant: false,
            test_nrmse: t,
        });
    }
    let adjusted = holm(&out.iter().map(|r| r.test.p).collect::<Vec<_>>());
    for (r, p) in out.iter_mut().zip(adjusted) {
        r.p_holm = p;
        r.significant = p <= alpha && r.gain > 0.0;
    }
    out.sort_by(|a, b| b.gain.total_cmp(&a.gain));
    Ok(RefitReport {
        fit_rows: fit_d.n,
        validation_rows: val_d.n,
        alpha,
        base_nrmse,
        base_test_nrmse: base_test,
        candidates: out,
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
