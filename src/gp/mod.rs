//! Exact Gaussian-process regression (thesis 2.3.3, 3.2): kernels, marginal-likelihood fit,
//! predictions. Reused by the dynamics models, BO and VRC.
//!
//! - Kernels: squared exponential ARD (Eq. 3.8) and Matérn 5/2 ARD (Eq. 2.11), signal
//!   variance times correlation plus white noise ([`Kernel`], [`kernel`]).
//! - Posterior (Eqs. 2.8-2.10, 3.9): mean `k_*^T alpha`, `alpha = (K + sn2 I)^-1 y`, and
//!   variance `k_** - k_*^T (K + sn2 I)^-1 k_*` through the Cholesky factor (faer).
//! - Hyperparameters (log lengthscales, log signal variance, log noise variance) maximise
//!   the log marginal likelihood ([`log_marginal_likelihood`], analytic gradient) by a
//!   bounded L-BFGS in log space ([`lbfgsb`]) from the initial values and then from
//!   `restarts` points drawn log-uniformly where the likelihood is informative (lengthscales
//!   near the inputs' spread, variances near the standardised targets': `restart_box`),
//!   keeping the best.
//!
//! The reference semantics are scikit-learn's `GaussianProcessRegressor(kernel =
//! ConstantKernel(1, (1e-5, 1e5)) * RBF(ones(D), (1e-5, 1e5)) + WhiteKernel(1, (1e-5, 1e5)),
//! normalize_y = True, n_restarts_optimizer = R)`: targets are standardised (mean, population
//! standard deviation) before fitting and predictions are mapped back; [`Gp::lml`] is the
//! likelihood of the standardised targets, as sklearn's `log_marginal_likelihood_value_`.
//! Unlike sklearn's `predict(return_std=True)`, whose white-noise kernel adds the noise
//! variance to every prediction, [`Gp::predict`] returns the variance of the latent `f`;
//! add [`Gp::noise_var`] for the variance of a new observation. Inputs are used as given:
//! the caller standardises them.
//!
//! Optimiser starts run side by side on the available cores (each with its own n x n
//! buffers); a lone start parallelises its own evaluations from n = 640 on. Every
//! evaluation is bitwise independent of the thread count (fixed-order reductions), so a fit
//! is deterministic for a seed. Subnormal numbers are flushed to zero during the linear
//! algebra (`fpenv`: they made evaluations at the tiny lengthscales of random restarts
//! 14x slower). During optimisation a covariance that is not positive
//! definite is a failed evaluation, which the line search backtracks from.
//!
//! If the covariance at the chosen hyperparameters is not numerically positive definite,
//! jitter of 1e-10, 1e-9, ... up to 1e-4 times the mean diagonal is added until the
//! Cholesky factorisation succeeds, and a warning is recorded in [`Gp::warnings`].

// The kernels take the data, hyperparameters and output buffers explicitly (no hidden
// state in the inner loops), and comparisons written `!(lo <= hi)` also reject NaN.
#![allow(
    clippy::too_many_arguments,
    clippy::type_complexity,
    clippy::neg_cmp_op_on_partial_ord,
    clippy::neg_multiply
)]

mod fpenv;
pub mod kernel;
pub mod lbfgsb;
mod lml;

#[cfg(test)]
mod tests;

use serde::{Deserialize, Serialize};

pub use kernel::Kernel;

use crate::par::cores as available_threads;
use crate::rng::Rng;
use lml::{evaluate, Workspace};

/// Errors of fitting, loading and evaluating a GP.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum GpError {
    #[error("GP data: {0}")]
    Shape(String),
    #[error("GP data: {0}")]
    NonFinite(String),
    #[error("the GP covariance matrix is not positive definite")]
    NotPositiveDefinite,
    #[error(
        "the GP covariance matrix is not positive definite even with jitter {0:.0e} on its \
         diagonal (duplicate inputs with tiny noise, or extreme hyperparameters)"
    )]
    IllConditioned(f64),
    #[error("no optimiser start could evaluate the marginal likelihood: {0}")]
    NoStart(String),
}

/// Hyperparameters in natural-log space: lengthscales `l_d`, signal variance `sigma_f^2`,
/// noise variance `sigma_n^2` (of the standardised targets).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hyper {
    pub log_lengthscale: Vec<f64>,
    pub log_signal_var: f64,
    pub log_noise_var: f64,
}

impl Hyper {
    /// scikit-learn's initial values: all lengthscales, signal and noise variance 1.
    pub fn ones(d: usize) -> Self {
        Hyper {
            log_lengthscale: vec![0.0; d],
            log_signal_var: 0.0,
            log_noise_var: 0.0,
        }
    }

    /// The optimiser's vector: log lengthscales, log signal variance, log noise variance.
    pub fn to_vec(&self) -> Vec<f64> {
        let mut v = self.log_lengthscale.clone();
        v.push(self.log_signal_var);
        v.push(self.log_noise_var);
        v
    }

    /// Inverse of [`Hyper::to_vec`].
    pub fn from_slice(v: &[f64]) -> Self {
        let d = v.len() - 2;
        Hyper {
            log_lengthscale: v[..d].to_vec(),
            log_signal_var: v[d],
            log_noise_var: v[d + 1],
        }
    }
}

/// Box bounds on the hyperparameters, `(lo, hi)` in natural-log space.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    pub log_lengthscale: (f64, f64),
    pub log_signal_var: (f64, f64),
    pub log_noise_var: (f64, f64),
}

impl Default for Bounds {
    /// scikit-learn's defaults: every hyperparameter in [1e-5, 1e5].
    fn default() -> Self {
        let b = (1e-5f64.ln(), 1e5f64.ln());
        Bounds {
            log_lengthscale: b,
            log_signal_var: b,
            log_noise_var: b,
        }
    }
}

impl Bounds {
    fn vectors(&self, d: usize) -> (Vec<f64>, Vec<f64>) {
        let mut lo = vec![self.log_lengthscale.0; d];
        let mut hi = vec![self.log_lengthscale.1; d];
        lo.push(self.log_signal_var.0);
        hi.push(self.log_signal_var.1);
        lo.push(self.log_noise_var.0);
        hi.push(self.log_noise_var.1);
        (lo, hi)
    }
}

/// How to fit: kernel, optimiser starts and limits, bounds, initial hyperparameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FitOptions {
    pub kernel: Kernel,
    /// Extra optimiser starts after the one from `initial` (sklearn's
    /// `n_restarts_optimizer`), drawn log-uniformly from `seed` where the likelihood is
    /// informative (sklearn draws them over the whole bounds).
    pub restarts: usize,
    pub seed: u64,
    /// L-BFGS iterations per start (scipy's default 15000).
    pub max_iter: usize,
    pub bounds: Bounds,
    /// The first start; `None` is all ones (sklearn's default).
    pub initial: Option<Hyper>,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            kernel: Kernel::SquaredExp,
            restarts: 0,
            seed: 0,
            max_iter: 15_000,
            bounds: Bounds::default(),
            initial: None,
        }
    }
}

/// What one optimiser start reached.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StartResult {
    pub start: Hyper,
    pub hyper: Hyper,
    /// Log marginal likelihood reached (`-inf` if the start could not be evaluated).
    pub lml: f64,
    pub iterations: usize,
    pub evaluations: usize,
    /// Why the optimiser stopped: `converged` (projected gradient below `pgtol`),
    /// `small-decrease` (relative decrease below `ftol`), `max-iterations`,
    /// `line-search-failed` or `start-failed` (empty in files written before it was kept).
    #[serde(default)]
    pub stopped: String,
}

/// The prediction at one point with its input gradients ([`Gp::predict_with_gradient`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PointPrediction {
    /// Posterior mean (Eq. 2.9), in target units.
    pub mean: f64,
    /// Latent variance (Eq. 2.10, clipped at 0), in target units squared.
    pub var: f64,
    /// `d mean / d x`, one per input.
    pub dmean: Vec<f64>,
    /// `d var / d x`, one per input (0 where the variance is clipped).
    pub dvar: Vec<f64>,
}

/// A GP conditioned on its training data. Serialises as kernel, hyperparameters and data;
/// loading refactorises the covariance (same result, no optimisation).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(try_from = "GpFile", into = "GpFile")]
pub struct Gp {
    pub kernel: Kernel,
    pub hyper: Hyper,
    /// Training inputs, n x d row-major.
    pub x: Vec<f64>,
    pub n: usize,
    pub d: usize,
    /// Training targets as given.
    pub y: Vec<f64>,
    /// Target standardisation (sklearn's `normalize_y`).
    pub y_mean: f64,
    pub y_std: f64,
    /// `(K + sn2 I)^-1 y_normalised`.
    pub alpha: Vec<f64>,
    /// Lower Cholesky factor of `K + (sn2 + jitter) I`, n x n column-major (lower triangle).
    chol: Vec<f64>,
    /// Log marginal likelihood of the standardised targets at `hyper`.
    pub lml: f64,
    /// Jitter added to the diagonal (0 unless the covariance was ill-conditioned).
    pub jitter: f64,
    pub warnings: Vec<String>,
    /// Per optimiser start, in order (empty for [`Gp::with_hyper`]).
    pub starts: Vec<StartResult>,
}

/// The serialised form of [`Gp`].
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct GpFile {
    kernel: Kernel,
    hyper: Hyper,
    n: usize,
    d: usize,
    x: Vec<f64>,
    y: Vec<f64>,
    lml: f64,
    #[serde(default)]
    warnings: Vec<String>,
    #[serde(default)]
    starts: Vec<StartResult>,
}

impl From<Gp> for GpFile {
    fn from(g: Gp) -> Self {
        GpFile {
            kernel: g.kernel,
            hyper: g.hyper,
            n: g.n,
            d: g.d,
            x: g.x,
            y: g.y,
            lml: g.lml,
            warnings: g.warnings,
            starts: g.starts,
        }
    }
}

impl TryFrom<GpFile> for Gp {
    type Error = GpError;
    fn try_from(f: GpFile) -> Result<Self, GpError> {
        let mut g = Gp::with_hyper(&f.x, f.n, f.d, &f.y, f.kernel, &f.hyper)?;
        // The stored likelihood is recomputed, not trusted: it must agree with the data and
        // hyperparameters it was stored with.
        if !(f.lml - g.lml).abs().le(&(1e-6 * g.lml.abs().max(1.0))) {
            return Err(GpError::Shape(format!(
                "stored lml {} disagrees with the data and hyperparameters ({})",
                f.lml, g.lml
            )));
        }
        g.warnings = f.warnings;
        g.starts = f.starts;
        Ok(g)
    }
}

fn check_data(x: &[f64], n: usize, d: usize, y: &[f64]) -> Result<(), GpError> {
    if n == 0 || d == 0 {
        return Err(GpError::Shape(format!(
            "need at least one point and one input dimension (got n = {n}, d = {d})"
        )));
    }
    if x.len() != n * d || y.len() != n {
        return Err(GpError::Shape(format!(
            "{} input values and {} targets for n = {n}, d = {d}",
            x.len(),
            y.len()
        )));
    }
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(GpError::NonFinite(format!(
            "input {i} (row {}) is {}",
            i / d,
            x[i]
        )));
    }
    if let Some(i) = y.iter().position(|v| !v.is_finite()) {
        return Err(GpError::NonFinite(format!("target {i} is {}", y[i])));
    }
    Ok(())
}

fn check_hyper(h: &Hyper, d: usize) -> Result<(), GpError> {
    if h.log_lengthscale.len() != d {
        return Err(GpError::Shape(format!(
            "{} lengthscales for {d} input dimensions",
            h.log_lengthscale.len()
        )));
    }
    if !h.to_vec().iter().all(|v| v.is_finite()) {
        return Err(GpError::NonFinite(format!("hyperparameters {h:?}")));
    }
    Ok(())
}

/// Standardised targets with their mean and standard deviation ([`crate::stats::mean_std`]), as
/// scikit-learn's `normalize_y`.
fn standardise(y: &[f64]) -> (Vec<f64>, f64, f64) {
    let (mean, std) = crate::stats::mean_std(y.iter().copied());
    (y.iter().map(|v| (v - mean) / std).collect(), mean, std)
}

/// Log marginal likelihood of targets `y` (used as given: standardise them first for
/// sklearn's `normalize_y` semantics) and its gradient with respect to
/// [`Hyper::to_vec`] (log lengthscales, log signal variance, log noise variance). No
/// jitter: a covariance that is not positive definite is an error.
pub fn log_marginal_likelihood(
    x: &[f64],
    n: usize,
    d: usize,
    y: &[f64],
    kernel: Kernel,
    hyper: &Hyper,
) -> Result<(f64, Vec<f64>), GpError> {
    check_data(x, n, d, y)?;
    check_hyper(hyper, d)?;
    let mut ws = Workspace::new(n, available_threads());
    let (lml, g, _) = evaluate(&mut ws, x, n, d, y, kernel, hyper, 0.0, true)?;
    Ok((lml, g))
}

/// Jitter levels tried when the factorisation fails, relative to the mean diagonal.
const JITTER_LADDER: [f64; 7] = [1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4];

/// Where the random restarts are drawn (log space): where the likelihood is informative,
/// within the bounds. A lengthscale from a tenth of to ten times its input's spread (the
/// population standard deviation; 1 for a constant input), the signal variance from 0.1 to
/// 10 and the noise variance from 1e-4 to 0.5 of the standardised targets' unit variance.
/// Drawn over the whole box instead (sklearn's rule), most restarts begin at lengthscales
/// near 1e-5 or 1e5, where the likelihood is flat, and stop there within a few iterations.
/// A coordinate whose region lies outside its bounds is drawn within the bounds.
fn restart_box(x: &[f64], n: usize, d: usize, lo: &[f64], hi: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (_, spread) = crate::stats::column_mean_std(&x[..n * d], d);
    let region = spread
        .iter()
        .map(|s| ((0.1 * s).ln(), (10.0 * s).ln()))
        .chain([(0.1f64.ln(), 10f64.ln()), (1e-4f64.ln(), 0.5f64.ln())]);
    region
        .zip(lo.iter().zip(hi))
        .map(|((a, b), (&l, &h))| {
            let (a, b) = (a.max(l), b.min(h));
            if a <= b {
                (a, b)
            } else {
                (l, h)
            }
        })
        .unzip()
}

/// Test points per block in prediction: bounds the n x block cross-covariance buffer.
const PREDICT_BLOCK: usize = 256;

/// Up to this many gradient inputs, [`Gp::predict_with_gradient_in`] takes the variance's
/// gradient from one forward substitution with several right-hand sides; beyond, from a
/// forward and a backward one (fewer operations, two passes over the factor).
pub const FEW_GRADIENT_DIMS: usize = 3;

impl Gp {
    /// Fit hyperparameters by maximising the log marginal likelihood, then condition.
    pub fn fit(x: &[f64], n: usize, d: usize, y: &[f64], opts: &FitOptions) -> Result<Gp, GpError> {
        check_data(x, n, d, y)?;
        let (lo, hi) = opts.bounds.vectors(d);
        if (0..d + 2).any(|i| !(lo[i] <= hi[i]) || !lo[i].is_finite() || !hi[i].is_finite()) {
            return Err(GpError::Shape(format!(
                "hyperparameter bounds must be finite with lo <= hi: {:?}",
                opts.bounds
            )));
        }
        let initial = opts.initial.clone().unwrap_or_else(|| Hyper::ones(d));
        check_hyper(&initial, d)?;
        let (yn, _, _) = standardise(y);
        // The starts: the initial values, then `restarts` log-uniform draws from one
        // stream, so that R restarts are the first R of R + 1.
        let mut rng = Rng::new(opts.seed);
        let (rlo, rhi) = restart_box(x, n, d, &lo, &hi);
        let mut starts = vec![initial.to_vec()];
        for _ in 0..opts.restarts {
            starts.push(
                (0..d + 2)
                    .map(|i| rlo[i] + (rhi[i] - rlo[i]) * rng.uniform())
                    .collect(),
            );
        }
        let lopts = lbfgsb::Options {
            max_iter: opts.max_iter,
            ..lbfgsb::Options::default()
        };
        // Starts run side by side, one per thread, each with its own buffers; when starts
        // finish and the queue is empty, the remaining ones take over the idle threads for
        // their evaluations. Every evaluation gives the same bits whatever its number of
        // threads, so results do not depend on the schedule.
        let hw = available_threads();
        let workers = hw.min(starts.len()).max(1);
        let next = std::sync::atomic::AtomicUsize::new(0);
        let active = std::sync::atomic::AtomicUsize::new(workers);
        let run_worker = || {
            use std::sync::atomic::Ordering::Relaxed;
            let mut ws = Workspace::new(n, 1);
            let mut done = Vec::new();
            loop {
                let k = next.fetch_add(1, Relaxed);
                let Some(s) = starts.get(k) else { break };
                let out = lbfgsb::minimize(
                    |theta| {
                        ws.set_threads(hw / active.load(Relaxed).max(1));
                        let h = Hyper::from_slice(theta);
                        match evaluate(&mut ws, x, n, d, &yn, opts.kernel, &h, 0.0, true) {
                            Ok((l, g, _)) => (-l, g.iter().map(|v| -v).collect()),
                            Err(_) => (f64::NAN, Vec::new()),
                        }
                    },
                    s,
                    &lo,
                    &hi,
                    &lopts,
                );
                done.push((k, out));
            }
            active.fetch_sub(1, Relaxed);
            done
        };
        let mut outcomes: Vec<(usize, lbfgsb::Outcome)> = if workers == 1 {
            run_worker()
        } else {
            std::thread::scope(|scope| {
                let handles: Vec<_> = (0..workers).map(|_| scope.spawn(run_worker)).collect();
                handles
                    .into_iter()
                    .flat_map(|h| h.join().expect("GP optimiser thread panicked"))
                    .collect()
            })
        };
        outcomes.sort_by_key(|(k, _)| *k);
        let mut results = Vec::with_capacity(starts.len());
        let mut warnings = Vec::new();
        for ((k, out), s) in outcomes.into_iter().zip(&starts) {
            let failed = out.status == lbfgsb::Status::StartFailed;
            if failed {
                warnings.push(format!(
                    "optimiser start {k} skipped: the covariance at {:?} is not positive \
                     definite",
                    Hyper::from_slice(s)
                ));
            }
            results.push(StartResult {
                start: Hyper::from_slice(s),
                hyper: Hyper::from_slice(&out.x),
                lml: if failed { f64::NEG_INFINITY } else { -out.f },
                iterations: out.iterations,
                evaluations: out.evaluations,
                stopped: out.status.name().to_string(),
            });
        }
        // Best start; ties go to the earlier one.
        let best = results
            .iter()
            .enumerate()
            .filter(|(_, r)| r.lml.is_finite())
            .fold(None::<(usize, f64)>, |acc, (i, r)| match acc {
                Some((_, l)) if l >= r.lml => acc,
                _ => Some((i, r.lml)),
            });
        let Some((best, _)) = best else {
            return Err(GpError::NoStart(warnings.join("; ")));
        };
        let mut gp = Gp::with_hyper(x, n, d, y, opts.kernel, &results[best].hyper)?;
        warnings.append(&mut gp.warnings);
        gp.warnings = warnings;
        gp.starts = results;
        Ok(gp)
    }

    /// Condition on the data at given hyperparameters (no optimisation), escalating jitter
    /// if the covariance is numerically singular.
    pub fn with_hyper(
        x: &[f64],
        n: usize,
        d: usize,
        y: &[f64],
        kernel: Kernel,
        hyper: &Hyper,
    ) -> Result<Gp, GpError> {
        check_data(x, n, d, y)?;
        check_hyper(hyper, d)?;
        let (yn, y_mean, y_std) = standardise(y);
        let mut ws = Workspace::new(n, available_threads());
        let mean_diag = hyper.log_signal_var.exp() + hyper.log_noise_var.exp();
        let mut warnings = Vec::new();
        let mut jitter = 0.0;
        let mut ladder = JITTER_LADDER.iter();
        let (lml, _, alpha) = loop {
            match evaluate(&mut ws, x, n, d, &yn, kernel, hyper, jitter, false) {
                Ok(r) => break r,
                Err(_) => match ladder.next() {
                    Some(rel) => jitter = rel * mean_diag,
                    None => return Err(GpError::IllConditioned(jitter)),
                },
            }
        };
        if jitter > 0.0 {
            warnings.push(format!(
                "added jitter {jitter:.0e} to the kernel diagonal: the covariance was \
                 ill-conditioned"
            ));
        }
        Ok(Gp {
            kernel,
            hyper: hyper.clone(),
            x: x.to_vec(),
            n,
            d,
            y: y.to_vec(),
            y_mean,
            y_std,
            alpha,
            chol: std::mem::take(&mut ws.a),
            lml,
            jitter,
            warnings,
            starts: Vec::new(),
        })
    }

    /// Lengthscales (input units).
    pub fn lengthscales(&self) -> Vec<f64> {
        self.hyper.log_lengthscale.iter().map(|v| v.exp()).collect()
    }

    /// Signal variance in target units (`sigma_f^2 y_std^2`).
    pub fn signal_var(&self) -> f64 {
        self.hyper.log_signal_var.exp() * self.y_std * self.y_std
    }

    /// Noise variance in target units (`sigma_n^2 y_std^2`): add it to [`Gp::predict`]'s
    /// variance for the predictive variance of a new noisy observation.
    pub fn noise_var(&self) -> f64 {
        self.hyper.log_noise_var.exp() * self.y_std * self.y_std
    }

    /// Posterior mean (Eq. 2.9) and variance of the latent function (Eq. 2.10, clipped at
    /// 0), in target units, at `m` points `xs` (m x d row-major).
    pub fn predict(&self, xs: &[f64], m: usize) -> (Vec<f64>, Vec<f64>) {
        let mut mean = vec![0.0; m];
        let mut var = vec![0.0; m];
        self.predict_into(xs, m, &mut mean, Some(&mut var));
        (mean, var)
    }

    /// Posterior mean and latent variance at one point `x` (d inputs), as [`Gp::predict`]
    /// gives them, with their gradients in `x`: what a controller that optimises over
    /// some of the inputs needs (thesis Eq. 3.19).
    ///
    /// With `k = k(x, X)` and `dk_i/dx_d = -g_i (x_d - X_id) / l_d^2` (the kernel's slope,
    /// [`Kernel`]), Eq. 2.9 gives `dmu/dx_d = y_std sum_i alpha_i dk_i/dx_d`, and Eq. 2.10
    /// `dvar/dx_d = -2 y_std^2 (K^-1 k) . dk/dx_d`, with `K^-1 k = L^-T L^-1 k`. Where the
    /// variance is clipped at 0 its gradient is 0. O(n^2 + n d).
    pub fn predict_with_gradient(&self, x: &[f64]) -> PointPrediction {
        let dims: Vec<usize> = (0..self.d).collect();
        self.point_prediction(x, &dims, false)
    }

    /// [`Gp::predict_with_gradient`] with the gradients in the inputs `dims` only
    /// (`dmean[c]` and `dvar[c]` are the derivatives in input `dims[c]`): what a solve over
    /// a few of the inputs needs (VRC's actions, the other inputs held by the state).
    ///
    /// With at most [`FEW_GRADIENT_DIMS`] of them, the variance's gradient comes from one
    /// forward substitution with `1 + dims.len()` right-hand sides, `dk . K^-1 k = (L^-1
    /// dk) . (L^-1 k)`, instead of a forward and a backward one: one pass over the factor
    /// instead of two, which is what an evaluation costs once the factor no longer fits
    /// in the core's cache (n = 300 is 720 kB).
    pub fn predict_with_gradient_in(&self, x: &[f64], dims: &[usize]) -> PointPrediction {
        self.point_prediction(x, dims, dims.len() <= FEW_GRADIENT_DIMS)
    }

    /// The prediction at `x` with its gradients in `dims`: by one forward substitution with
    /// several right-hand sides (`one_pass`) or by a forward and a backward one.
    fn point_prediction(&self, x: &[f64], dims: &[usize], one_pass: bool) -> PointPrediction {
        assert_eq!(x.len(), self.d, "predict_with_gradient: {} inputs", self.d);
        assert!(
            dims.iter().all(|&j| j < self.d),
            "predict_with_gradient_in: dims beyond {} inputs",
            self.d
        );
        let (n, d, nd) = (self.n, self.d, dims.len());
        let ls = self.lengthscales();
        let inv_l2: Vec<f64> = ls.iter().map(|l| 1.0 / (l * l)).collect();
        let sf2 = self.hyper.log_signal_var.exp();
        let _f = fpenv::Flushed::new();
        // k(x, X) in b[..n] and the kernel's slopes; in one pass, b's column
        // 1 + c is dk/dx_{dims[c]}, with dk_i/dx_j = -slope_i (x_j - X_ij) / l_j^2.
        let mut b = vec![0.0; if one_pass { n * (1 + nd) } else { n }];
        let mut slope = vec![0.0; n];
        for i in 0..n {
            let row = &self.x[i * d..(i + 1) * d];
            let r2: f64 = (0..d).map(|j| (x[j] - row[j]).powi(2) * inv_l2[j]).sum();
            let (ki, gi) = self.kernel.eval_with_slope(r2, sf2);
            b[i] = ki;
            slope[i] = gi;
            if one_pass {
                for (c, &j) in dims.iter().enumerate() {
                    b[(1 + c) * n + i] = -gi * (x[j] - row[j]) * inv_l2[j];
                }
            }
        }
        // sum_i w_i dk_i/dx_{dims[c]} for each c.
        let contract = |w: &[f64]| -> Vec<f64> {
            let mut g = vec![0.0; nd];
            for i in 0..n {
                let c = w[i] * slope[i];
                if c != 0.0 {
                    let row = &self.x[i * d..(i + 1) * d];
                    for (gc, &j) in g.iter_mut().zip(dims) {
                        *gc -= c * (x[j] - row[j]) * inv_l2[j];
                    }
                }
            }
            g
        };
        let dot = |a: &[f64], b: &[f64]| -> f64 { a.iter().zip(b).map(|(a, b)| a * b).sum() };
        let f = dot(&b[..n], &self.alpha);
        let mean = self.y_mean + self.y_std * f;
        let dmean: Vec<f64> = contract(&self.alpha)
            .into_iter()
            .map(|g| self.y_std * g)
            .collect();
        let l = faer::MatRef::from_column_major_slice(&self.chol, n, n);
        let solve_lower = |m: &mut [f64], cols: usize| {
            faer::linalg::triangular_solve::solve_lower_triangular_in_place(
                l,
                faer::MatMut::from_column_major_slice_mut(m, n, cols),
                faer::Par::Seq,
            )
        };
        let (q, dq) = if one_pass {
            // V = L^-1 [k | dk]: q = |v_0|^2 (Eq. 2.10's k^T K^-1 k), dq_c = 2 v_0 . v_c.
            solve_lower(&mut b, 1 + nd);
            let (v0, rest) = b.split_at(n);
            let dq: Vec<f64> = rest.chunks_exact(n).map(|vc| 2.0 * dot(v0, vc)).collect();
            (dot(v0, v0), dq)
        } else {
            // v = L^-1 k, then w = L^-T v = K^-1 k: dq_c = 2 w . dk_c.
            solve_lower(&mut b, 1);
            let q = dot(&b, &b);
            faer::linalg::triangular_solve::solve_upper_triangular_in_place(
                l.transpose(),
                faer::MatMut::from_column_major_slice_mut(&mut b, n, 1),
                faer::Par::Seq,
            );
            (q, contract(&b).into_iter().map(|g| 2.0 * g).collect())
        };
        crate::par::clear_upper_simd_state();
        let y2 = self.y_std * self.y_std;
        let latent = sf2 - q;
        let (var, dvar) = if latent > 0.0 {
            (latent * y2, dq.into_iter().map(|g| -y2 * g).collect())
        } else {
            (0.0, vec![0.0; nd])
        };
        PointPrediction {
            mean,
            var,
            dmean,
            dvar,
        }
    }

    /// Posterior mean only (no triangular solves).
    pub fn predict_mean(&self, xs: &[f64], m: usize) -> Vec<f64> {
        let mut mean = vec![0.0; m];
        self.predict_into(xs, m, &mut mean, None);
        mean
    }

    fn predict_into(&self, xs: &[f64], m: usize, mean: &mut [f64], var: Option<&mut [f64]>) {
        assert_eq!(
            xs.len(),
            m * self.d,
            "predict: {m} points of {} inputs",
            self.d
        );
        let (n, d) = (self.n, self.d);
        let ls = self.lengthscales();
        let z = kernel::scaled_dim_major(&self.x, n, d, &ls);
        let sf2 = self.hyper.log_signal_var.exp();
        // Blocks of test points; each thread takes every T-th block and writes only its
        // blocks' outputs, so results do not depend on the number of threads.
        let nblocks = m.div_ceil(PREDICT_BLOCK);
        let threads = available_threads().min(nblocks).max(1);
        let mut mean_parts: Vec<&mut [f64]> = mean.chunks_mut(PREDICT_BLOCK).collect();
        let mut var_parts: Vec<Option<&mut [f64]>> = match var {
            Some(v) => v.chunks_mut(PREDICT_BLOCK).map(Some).collect(),
            None => (0..nblocks).map(|_| None).collect(),
        };
        let mut jobs: Vec<Vec<(usize, &mut [f64], Option<&mut [f64]>)>> =
            (0..threads).map(|_| Vec::new()).collect();
        for (b, (mp, vp)) in mean_parts.drain(..).zip(var_parts.drain(..)).enumerate() {
            jobs[b % threads].push((b, mp, vp));
        }
        let run = |jobs: Vec<(usize, &mut [f64], Option<&mut [f64]>)>| {
            // Subnormals flushed to zero, as in the fit (`fpenv`).
            let _f = fpenv::Flushed::new();
            let mut kstar = vec![0.0; n * PREDICT_BLOCK];
            for (b, mp, vp) in jobs {
                let t0 = b * PREDICT_BLOCK;
                let mb = mp.len();
                let zs = kernel::scaled_dim_major(&xs[t0 * d..(t0 + mb) * d], mb, d, &ls);
                let ks = &mut kstar[..n * mb];
                kernel::cross_columns(self.kernel, &z, n, d, &zs, mb, sf2, ks);
                for (t, out) in mp.iter_mut().enumerate() {
                    let col = &ks[t * n..(t + 1) * n];
                    let f: f64 = col.iter().zip(&self.alpha).map(|(a, b)| a * b).sum();
                    *out = self.y_mean + self.y_std * f;
                }
                if let Some(vp) = vp {
                    let l = faer::MatRef::from_column_major_slice(&self.chol, n, n);
                    let rhs = faer::MatMut::from_column_major_slice_mut(ks, n, mb);
                    faer::linalg::triangular_solve::solve_lower_triangular_in_place(
                        l,
                        rhs,
                        faer::Par::Seq,
                    );
                    crate::par::clear_upper_simd_state();
                    for (t, out) in vp.iter_mut().enumerate() {
                        let v = &ks[t * n..(t + 1) * n];
                        let q: f64 = v.iter().map(|a| a * a).sum();
                        *out = (sf2 - q).max(0.0) * self.y_std * self.y_std;
                    }
                }
            }
        };
        if threads == 1 {
            for j in jobs {
                run(j);
            }
        } else {
            let run = &run;
            std::thread::scope(|s| {
                for j in jobs {
                    s.spawn(move || run(j));
                }
            });
        }
    }
}
