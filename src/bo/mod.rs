//! Bayesian optimisation of a black-box objective in a box (thesis 2.3.3, the engine behind
//! Algorithm 1 and `pam tune-bo`). Owns the search space ([`Space`]), the expected-improvement
//! acquisition with its normal CDF ([`erf`], [`erfc`], [`expected_improvement`]), the
//! step-wise optimiser ([`Optimizer`]: ask for a point, run the objective, tell the result),
//! and the closed loop ([`minimize`]). It knows nothing about robots: a caller runs its own
//! objective (a rollout, a tracking experiment) between `ask` and `tell`.
//!
//! Thesis equations implemented here:
//! - Eq. 2.11, the Matérn-5/2 ARD kernel with a white-noise term, through [`crate::gp`]
//!   ([`Kernel::Matern52`]); Eqs. 2.8-2.10, the posterior mean and latent variance.
//! - Eqs. 2.12-2.14: the next query maximises the expected improvement
//!   `E[max(0, f' - f(x))]` over the GP posterior, with `f'` the smallest observed value.
//!
//! The algorithm (close to scikit-optimize's `gp_minimize` with `acq_func = "EI"`, except
//! that `xi` is in units of the standardised objective and the acquisition is polished to
//! convergence rather than for skopt's 20 iterations):
//! 1. Inputs are scaled to the unit cube `[0, 1]^D`; every point handed out is mapped back
//!    to the box and clamped into it.
//! 2. The first [`BoOptions::initial`] points are a seeded random Latin-hypercube design.
//! 3. After every `tell`, a GP with the Matérn-5/2 ARD kernel is fitted to all observations
//!    (targets standardised by the GP, sklearn's `normalize_y`): hyperparameters maximise
//!    the marginal likelihood within [`bo_bounds`], starting from the previous fit's
//!    hyperparameters plus [`BoOptions::restarts`] random starts seeded by (seed, number of
//!    observations). The fitted white-noise variance absorbs noisy observations.
//! 4. An acquisition draws [`BoOptions::candidates`] points from a stream seeded by (seed,
//!    number of observations): 80 % uniform in the cube, 20 % Gaussian perturbations of the
//!    best observations. Their expected improvement (Eq. 2.14, with the latent variance of
//!    Eq. 2.10: [`Gp::predict`] adds no noise term) comes from one batched prediction; the
//!    [`BoOptions::polish`] best are refined by a bounded quasi-Newton method (projected
//!    L-BFGS, [`crate::gp::lbfgsb`]) on the analytic gradient of EI.
//! 5. The point of highest expected improvement that is not an already observed point is
//!    proposed; if the expected improvement is 0 everywhere (or no model could be fitted),
//!    a uniform point from the same stream is proposed instead.
//!
//! Every stochastic step is seeded and runs in a fixed order (the GP fit and prediction are
//! themselves independent of the thread count), so a seed and a sequence of observations
//! give the same proposals bit for bit.

// Candidate and design points are stored row-major and read with explicit indices.
#![allow(clippy::needless_range_loop)]

#[cfg(test)]
mod tests;

use serde::{Deserialize, Serialize};

use crate::gp::{lbfgsb, Bounds, FitOptions, Gp, Hyper, Kernel};
use crate::rng::Rng;

/// A box `lo <= x <= hi` (per dimension, all finite, `lo < hi`), the search space.
#[derive(Clone, Debug, PartialEq)]
pub struct Space {
    lo: Vec<f64>,
    hi: Vec<f64>,
}

/// Why an optimiser could not be set up or told a point.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoError {
    #[error("search space: need as many lower as upper bounds, at least one (got {lo} and {hi})")]
    Shape { lo: usize, hi: usize },
    #[error(
        "search space: dimension {k} has bounds [{lo}, {hi}]; they must be finite with lo < hi"
    )]
    Bounds { k: usize, lo: f64, hi: f64 },
    #[error("BO options: need at least one initial point")]
    NoInitial,
    #[error("BO options: need at least one candidate per acquisition")]
    NoCandidates,
    #[error("BO options: xi must be finite and non-negative (got {0})")]
    Xi(f64),
    #[error("BO: point {x:?} is not in the search space [{lo:?}, {hi:?}]")]
    OutOfSpace {
        x: Vec<f64>,
        lo: Vec<f64>,
        hi: Vec<f64>,
    },
}

impl Space {
    /// The box `[lo_k, hi_k]`; rejects empty or mismatched bounds, non-finite bounds,
    /// `lo_k >= hi_k`, and widths that overflow.
    pub fn new(lo: Vec<f64>, hi: Vec<f64>) -> Result<Space, BoError> {
        if lo.is_empty() || lo.len() != hi.len() {
            return Err(BoError::Shape {
                lo: lo.len(),
                hi: hi.len(),
            });
        }
        for (k, (&l, &h)) in lo.iter().zip(&hi).enumerate() {
            if !l.is_finite() || !h.is_finite() || l >= h || !(h - l).is_finite() {
                return Err(BoError::Bounds { k, lo: l, hi: h });
            }
        }
        Ok(Space { lo, hi })
    }

    /// Number of dimensions.
    pub fn dim(&self) -> usize {
        self.lo.len()
    }

    pub fn lo(&self) -> &[f64] {
        &self.lo
    }

    pub fn hi(&self) -> &[f64] {
        &self.hi
    }

    /// Whether `x` has the right length and lies in the box (bounds included).
    pub fn contains(&self, x: &[f64]) -> bool {
        x.len() == self.dim() && (0..self.dim()).all(|k| self.lo[k] <= x[k] && x[k] <= self.hi[k])
    }

    /// A point of the box in unit-cube coordinates.
    fn to_unit(&self, x: &[f64]) -> Vec<f64> {
        (0..self.dim())
            .map(|k| (x[k] - self.lo[k]) / (self.hi[k] - self.lo[k]))
            .collect()
    }

    /// A unit-cube point in the box, clamped so that rounding never leaves it.
    fn to_box(&self, u: &[f64]) -> Vec<f64> {
        (0..self.dim())
            .map(|k| (self.lo[k] + u[k] * (self.hi[k] - self.lo[k])).clamp(self.lo[k], self.hi[k]))
            .collect()
    }
}

/// Below this |x|, erf comes from its power series; above, erfc from its continued fraction.
/// Both reach about 1e-15 relative accuracy there (the series in at most 25 terms, the
/// fraction in at most 45), and each is accurate on its own side.
const ERF_SPLIT: f64 = 1.5;

/// Beyond this, erfc(x) is far below the smallest subnormal number (erfc(28) ~ 6e-343).
const ERFC_ZERO: f64 = 28.0;

/// `erf(x) = 2/sqrt(pi) exp(-x^2) sum_n 2^n x^(2n+1) / (1 * 3 * ... * (2n+1))` (Abramowitz
/// and Stegun 7.1.6): all terms positive, so no cancellation; for |x| < [`ERF_SPLIT`].
fn erf_series(x: f64) -> f64 {
    let x2 = x * x;
    let mut term = x;
    let mut sum = x;
    let mut n = 0.0;
    while term.abs() > f64::EPSILON * 0.25 * sum.abs() {
        n += 1.0;
        term *= 2.0 * x2 / (2.0 * n + 1.0);
        sum += term;
    }
    std::f64::consts::FRAC_2_SQRT_PI * (-x2).exp() * sum
}

/// erfc(x) for `x >= ERF_SPLIT` by the even contraction of Laplace's continued fraction
/// (Abramowitz and Stegun 7.1.14):
/// `erfc(x) = 2x exp(-x^2)/sqrt(pi) / (2x^2+1 - 1*2/(2x^2+5 - 3*4/(2x^2+9 - ...)))`,
/// evaluated by the modified Lentz method until a convergent changes by less than one ulp.
fn erfc_fraction(x: f64) -> f64 {
    if x > ERFC_ZERO {
        return 0.0;
    }
    let b0 = 2.0 * x * x + 1.0;
    let tiny = 1e-300;
    let (mut f, mut c, mut d) = (b0, b0, 0.0);
    // At x = 1.5 the fraction converges in 45 steps; the cap is never reached.
    for k in 1..200 {
        let k = k as f64;
        let a = -(2.0 * k - 1.0) * (2.0 * k);
        let b = b0 + 4.0 * k;
        d = b + a * d;
        if d == 0.0 {
            d = tiny;
        }
        d = 1.0 / d;
        c = b + a / c;
        if c == 0.0 {
            c = tiny;
        }
        let delta = c * d;
        f *= delta;
        if (delta - 1.0).abs() <= f64::EPSILON {
            break;
        }
    }
    x * (-x * x).exp() * std::f64::consts::FRAC_2_SQRT_PI / f
}

/// The error function, to about 1e-15 relative accuracy.
pub fn erf(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    if x.abs() < ERF_SPLIT {
        erf_series(x)
    } else {
        (1.0 - erfc_fraction(x.abs())).copysign(x)
    }
}

/// The complementary error function `1 - erf(x)`, to about 1e-15 relative accuracy down to
/// the subnormal range (so that the normal tail far below the mean stays accurate).
pub fn erfc(x: f64) -> f64 {
    if x.is_nan() {
        f64::NAN
    } else if x < 0.0 {
        2.0 - erfc(-x)
    } else if x < ERF_SPLIT {
        1.0 - erf_series(x)
    } else {
        erfc_fraction(x)
    }
}

/// Standard normal CDF, `Phi(z) = erfc(-z / sqrt 2) / 2` (accurate in the lower tail).
pub fn norm_cdf(z: f64) -> f64 {
    0.5 * erfc(-z * std::f64::consts::FRAC_1_SQRT_2)
}

/// Standard normal density `phi(z)`.
pub fn norm_pdf(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// Expected improvement for minimisation, Eqs. 2.13-2.14 with an exploration margin:
/// `E[max(0, f_best - xi - f)]` for `f ~ N(mu, sigma^2)`, in closed form
/// `(f_best - mu - xi) Phi(z) + sigma phi(z)` with `z = (f_best - mu - xi) / sigma`.
/// At `sigma = 0` it is the limit `max(0, f_best - mu - xi)`, which is 0 whenever
/// `mu >= f_best - xi` (an observed point of a noise-free model). Never negative.
pub fn expected_improvement(mu: f64, sigma: f64, f_best: f64, xi: f64) -> f64 {
    let imp = f_best - mu - xi;
    if sigma.is_nan() || sigma <= 0.0 {
        return imp.max(0.0);
    }
    let z = imp / sigma;
    // Eq. 2.14 integrated over the posterior of Eq. 2.8.
    (imp * norm_cdf(z) + sigma * norm_pdf(z)).max(0.0)
}

/// Hyperparameter bounds of the surrogate (on the unit cube and standardised targets):
/// lengthscales in [1e-2, 1e2] (from a hundredth of the box to far beyond it), signal
/// variance in [1e-2, 1e3] (skopt's), noise variance in [1e-6, 1] relative to the target
/// variance (1e-6 keeps the covariance well conditioned when points nearly repeat; 1 is all
/// the variance there is).
pub fn bo_bounds() -> Bounds {
    Bounds {
        log_lengthscale: (1e-2f64.ln(), 1e2f64.ln()),
        log_signal_var: (1e-2f64.ln(), 1e3f64.ln()),
        log_noise_var: (1e-6f64.ln(), 0.0),
    }
}

/// The first hyperparameter start before any fit: lengthscales 0.3 of the box, signal
/// variance 1 (the standardised targets' variance), noise variance 1e-2.
fn initial_hyper(d: usize) -> Hyper {
    Hyper {
        log_lengthscale: vec![0.3f64.ln(); d],
        log_signal_var: 0.0,
        log_noise_var: 1e-2f64.ln(),
    }
}

/// L-BFGS iterations per hyperparameter start: with a few dozen points and D + 2
/// parameters the fit converges in far fewer; the cap bounds the time of a pathological one.
const FIT_MAX_ITER: usize = 1000;

/// Share of the candidates that perturb the best observations (the rest are uniform).
const LOCAL_SHARE: f64 = 0.2;
/// How many of the best observations the local candidates perturb.
const LOCAL_CENTRES: usize = 5;
/// Standard deviations of the local perturbations, in unit-cube units, used in turn.
const LOCAL_SCALES: [f64; 3] = [0.1, 0.03, 0.01];

/// Iterations of the quasi-Newton polish of each of the best candidates (skopt caps its
/// L-BFGS-B at 20; EI is cheap here, so the polish is run close to convergence).
const POLISH_MAX_ITER: usize = 100;

/// Labels of the random streams, combined with the number of observations.
const STREAM_DESIGN: u64 = 1;
const STREAM_CANDIDATES: u64 = 2;
const STREAM_FIT: u64 = 3;

fn stream_label(tag: u64, n: usize) -> u64 {
    (tag << 32) | n as u64
}

/// A seed for [`FitOptions::seed`], derived from the run's seed and a label (53 bits).
fn derived_seed(seed: u64, label: u64) -> u64 {
    (Rng::stream(seed, label).uniform() * (1u64 << 53) as f64) as u64
}

/// Settings of the optimiser.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BoOptions {
    /// Points of the random initial design (a Latin hypercube) before the GP proposes any;
    /// at least 1. Default 5; 2 D + 1 is a common choice for D > 2.
    pub initial: usize,
    /// Random candidates per acquisition; at least 1. Default 2000.
    pub candidates: usize,
    /// How many of the best candidates are refined by the local search. Default 5.
    pub polish: usize,
    /// Extra random starts of each GP hyperparameter fit. Default 2.
    pub restarts: usize,
    /// Seed of the initial design, the candidates and the hyperparameter restarts.
    pub seed: u64,
    /// Exploration margin of the expected improvement, in units of the standardised
    /// objective (its standard deviation over the observations). Default 0.001. skopt uses
    /// 0.01 in the objective's own units; in standardised units improvements much smaller
    /// than `xi` standard deviations earn little EI, so a wide spread (outliers, failures)
    /// would stop the refinement early: on Branin with 40 evaluations, 17 of 20 seeds come
    /// within 0.05 of the minimum with 0.01, all 20 with 0.001.
    pub xi: f64,
}

impl Default for BoOptions {
    fn default() -> Self {
        BoOptions {
            initial: 5,
            candidates: 2000,
            polish: 5,
            restarts: 2,
            seed: 0,
            xi: 0.001,
        }
    }
}

impl BoOptions {
    fn validate(&self) -> Result<(), BoError> {
        if self.initial == 0 {
            return Err(BoError::NoInitial);
        }
        if self.candidates == 0 {
            return Err(BoError::NoCandidates);
        }
        if !self.xi.is_finite() || self.xi < 0.0 {
            return Err(BoError::Xi(self.xi));
        }
        Ok(())
    }
}

/// Ask/tell Bayesian optimiser (minimisation).
///
/// Non-finite objective values (NaN, +-inf: a failed or unstable rollout) are kept in the
/// history as given and never count as best; for the surrogate each is replaced by the
/// worst finite value among all observations at the time of the fit, so the region is
/// modelled as bad rather than dropped (the thesis's point that BO learns from runs that
/// would break the system). Until two finite values exist there is no model and proposals
/// after the initial design are uniform random.
#[derive(Clone, Debug)]
pub struct Optimizer {
    space: Space,
    opts: BoOptions,
    /// Observations as told: point in the box, objective value.
    history: Vec<(Vec<f64>, f64)>,
    /// The same points in unit-cube coordinates, row-major.
    unit: Vec<f64>,
    /// The initial Latin-hypercube design, unit cube, row-major.
    design: Vec<f64>,
    model: Option<Gp>,
    /// The proposal for the current number of observations, once computed.
    proposal: Option<Vec<f64>>,
    warnings: Vec<String>,
}

impl Optimizer {
    pub fn new(space: Space, opts: BoOptions) -> Result<Self, BoError> {
        opts.validate()?;
        let d = space.dim();
        let design = latin_hypercube(
            opts.initial,
            d,
            &mut Rng::stream(opts.seed, stream_label(STREAM_DESIGN, 0)),
        );
        Ok(Optimizer {
            space,
            opts,
            history: Vec::new(),
            unit: Vec::new(),
            design,
            model: None,
            proposal: None,
            warnings: Vec::new(),
        })
    }

    /// The next point to evaluate, in the box: the initial design first, then the argmax of
    /// the expected improvement. A function of the seed and the observations so far:
    /// asking again before telling gives the same point.
    pub fn ask(&mut self) -> Vec<f64> {
        if let Some(p) = &self.proposal {
            return p.clone();
        }
        let n = self.history.len();
        let d = self.space.dim();
        let u = if n < self.opts.initial {
            self.design[n * d..(n + 1) * d].to_vec()
        } else {
            self.acquire()
        };
        let x = self.space.to_box(&u);
        self.proposal = Some(x.clone());
        x
    }

    /// Record an observation `f(x) = y` (any point of the box, asked or not) and refit the
    /// surrogate. Rejects points of the wrong length or outside the box (nothing is
    /// recorded). A non-finite `y` is recorded (see [`Optimizer`]). If the GP fit fails the
    /// observation stays, a warning is kept ([`Optimizer::warnings`]) and the next
    /// proposal is random.
    pub fn tell(&mut self, x: Vec<f64>, y: f64) -> Result<(), BoError> {
        if !self.space.contains(&x) {
            return Err(BoError::OutOfSpace {
                x,
                lo: self.space.lo.clone(),
                hi: self.space.hi.clone(),
            });
        }
        self.unit.extend(self.space.to_unit(&x));
        self.history.push((x, y));
        self.proposal = None;
        self.refit();
        Ok(())
    }

    /// The best observation (smallest finite value; the earliest among ties).
    pub fn best(&self) -> Option<(Vec<f64>, f64)> {
        let mut best: Option<&(Vec<f64>, f64)> = None;
        for obs in self.history.iter().filter(|(_, y)| y.is_finite()) {
            if best.is_none_or(|b| obs.1 < b.1) {
                best = Some(obs);
            }
        }
        best.cloned()
    }

    /// The recommendation under noise: the observed point (with a finite value) of smallest
    /// posterior mean, and that mean. Without a model, [`Optimizer::best`].
    pub fn recommend(&self) -> Option<(Vec<f64>, f64)> {
        let Some(gp) = &self.model else {
            return self.best();
        };
        let mean = gp.predict_mean(&self.unit, self.history.len());
        let mut best: Option<(usize, f64)> = None;
        for (i, (_, y)) in self.history.iter().enumerate() {
            if y.is_finite() && best.is_none_or(|(_, m)| mean[i] < m) {
                best = Some((i, mean[i]));
            }
        }
        best.map(|(i, m)| (self.history[i].0.clone(), m))
    }

    /// All observations in the order told.
    pub fn history(&self) -> &[(Vec<f64>, f64)] {
        &self.history
    }

    /// The current surrogate, if any: inputs in unit-cube coordinates, targets as told with
    /// failures replaced by the worst finite value.
    pub fn model(&self) -> Option<&Gp> {
        self.model.as_ref()
    }

    /// Failed GP fits, one message each.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    pub fn space(&self) -> &Space {
        &self.space
    }

    pub fn options(&self) -> &BoOptions {
        &self.opts
    }

    /// Fit the GP to all observations (step 3 of the module doc).
    fn refit(&mut self) {
        let n = self.history.len();
        let finite: Vec<f64> = self
            .history
            .iter()
            .map(|(_, y)| *y)
            .filter(|y| y.is_finite())
            .collect();
        if finite.len() < 2 {
            self.model = None;
            return;
        }
        let worst = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let y: Vec<f64> = self
            .history
            .iter()
            .map(|(_, y)| if y.is_finite() { *y } else { worst })
            .collect();
        let d = self.space.dim();
        let fit = FitOptions {
            kernel: Kernel::Matern52,
            restarts: self.opts.restarts,
            seed: derived_seed(self.opts.seed, stream_label(STREAM_FIT, n)),
            max_iter: FIT_MAX_ITER,
            bounds: bo_bounds(),
            initial: Some(
                self.model
                    .as_ref()
                    .map_or_else(|| initial_hyper(d), |g| g.hyper.clone()),
            ),
        };
        match Gp::fit(&self.unit, n, d, &y, &fit) {
            Ok(gp) => self.model = Some(gp),
            Err(e) => {
                self.warnings.push(format!(
                    "BO: GP fit after {n} observations failed ({e}); next point is random"
                ));
                self.model = None;
            }
        }
    }

    /// Expected improvement (standardised units) at `m` unit-cube points.
    fn ei_batch(&self, gp: &Gp, u: &[f64], m: usize) -> Vec<f64> {
        // `predict` returns the latent variance (no noise term), which is what EI needs:
        // the improvement is of the function, not of a noisy observation of it.
        let (mean, var) = gp.predict(u, m);
        let f_best = Self::f_best_standardised(gp);
        mean.iter()
            .zip(&var)
            .map(|(mu, v)| {
                let mu = (mu - gp.y_mean) / gp.y_std;
                expected_improvement(mu, v.sqrt() / gp.y_std, f_best, self.opts.xi)
            })
            .collect()
    }

    /// f' of Eq. 2.14 in standardised units: the smallest observed value (the GP's targets,
    /// failures replaced by the worst).
    fn f_best_standardised(gp: &Gp) -> f64 {
        let f_best = gp.y.iter().copied().fold(f64::INFINITY, f64::min);
        (f_best - gp.y_mean) / gp.y_std
    }

    /// Expected improvement (standardised units) at one unit-cube point and its gradient.
    /// With `mu`, `s` the standardised posterior mean and latent standard deviation and
    /// `z = (f' - mu - xi) / s`, Eq. 2.14 is `EI = (f' - mu - xi) Phi(z) + s phi(z)`, whose
    /// partial derivatives are `dEI/dmu = -Phi(z)` and `dEI/ds = phi(z)`; the chain rule
    /// through [`Gp::predict_with_gradient`] (Eqs. 2.9, 2.10) with `ds/dx = dvar/dx / (2 s)`
    /// gives the input gradient. Where `s = 0` (an observed point of a noise-free model)
    /// EI is `max(0, f' - mu - xi)` and its gradient `-dmu/dx` or 0.
    fn ei_with_gradient(&self, gp: &Gp, f_best: f64, u: &[f64]) -> (f64, Vec<f64>) {
        let p = gp.predict_with_gradient(u);
        let mu = (p.mean - gp.y_mean) / gp.y_std;
        let dmu: Vec<f64> = p.dmean.iter().map(|g| g / gp.y_std).collect();
        let imp = f_best - mu - self.opts.xi;
        let s = p.var.sqrt() / gp.y_std;
        if s.is_nan() || s <= 0.0 {
            return if imp > 0.0 {
                (imp, dmu.iter().map(|g| -g).collect())
            } else {
                (0.0, vec![0.0; u.len()])
            };
        }
        let z = imp / s;
        let (cdf, pdf) = (norm_cdf(z), norm_pdf(z));
        let ei = expected_improvement(mu, s, f_best, self.opts.xi);
        // ds/dx in standardised units: var is in target units squared.
        let grad = (0..u.len())
            .map(|k| {
                let ds = p.dvar[k] / (2.0 * s * gp.y_std * gp.y_std);
                -cdf * dmu[k] + pdf * ds
            })
            .collect();
        (ei, grad)
    }

    /// Refine a candidate `(u, ei)` by maximising the expected improvement over the unit
    /// cube with the bounded quasi-Newton method of [`crate::gp::lbfgsb`] (as skopt does
    /// with L-BFGS-B from its best candidates), on `-EI / EI(u)` so that the stopping
    /// tolerances are relative to the start's improvement. Never returns a worse point than
    /// the start; a start of zero improvement (flat EI) is returned as it is.
    fn polish(&self, gp: &Gp, f_best: f64, u: Vec<f64>, ei: f64) -> (Vec<f64>, f64) {
        if ei <= 0.0 || !ei.is_finite() {
            return (u, ei);
        }
        let d = u.len();
        let opts = lbfgsb::Options {
            max_iter: POLISH_MAX_ITER,
            max_evals: 4 * POLISH_MAX_ITER,
            ..lbfgsb::Options::default()
        };
        let out = lbfgsb::minimize(
            |x| {
                let (e, g) = self.ei_with_gradient(gp, f_best, x);
                (-e / ei, g.into_iter().map(|v| -v / ei).collect())
            },
            &u,
            &vec![0.0; d],
            &vec![1.0; d],
            &opts,
        );
        let polished = -out.f * ei;
        if out.status != lbfgsb::Status::StartFailed && polished > ei {
            (out.x, polished)
        } else {
            (u, ei)
        }
    }

    /// Steps 4 and 5 of the module doc: the unit-cube point to propose.
    fn acquire(&self) -> Vec<f64> {
        let n = self.history.len();
        let d = self.space.dim();
        let mut rng = Rng::stream(self.opts.seed, stream_label(STREAM_CANDIDATES, n));
        let fallback: Vec<f64> = (0..d).map(|_| rng.uniform()).collect();
        let Some(gp) = &self.model else {
            return fallback;
        };
        let m = self.opts.candidates;
        let n_local = (LOCAL_SHARE * m as f64) as usize;
        let mut cand = Vec::with_capacity(m * d);
        for _ in 0..(m - n_local) * d {
            cand.push(rng.uniform());
        }
        // Centres of the local candidates: the best observations by the surrogate's targets
        // (failures count as the worst), ties to the earliest.
        let mut centres: Vec<usize> = (0..n).collect();
        centres.sort_by(|&a, &b| gp.y[a].total_cmp(&gp.y[b]));
        centres.truncate(LOCAL_CENTRES);
        for i in 0..n_local {
            let c = centres[i % centres.len()];
            let scale = LOCAL_SCALES[(i / centres.len()) % LOCAL_SCALES.len()];
            for k in 0..d {
                cand.push((self.unit[c * d + k] + scale * rng.normal()).clamp(0.0, 1.0));
            }
        }

        let ei = self.ei_batch(gp, &cand, m);
        let mut order: Vec<usize> = (0..m).collect();
        order.sort_by(|&a, &b| ei[b].total_cmp(&ei[a]));
        // The polished best candidates and the rest as they are, best first.
        let f_best = Self::f_best_standardised(gp);
        let mut ranked: Vec<(Vec<f64>, f64)> = order
            .iter()
            .enumerate()
            .map(|(r, &i)| {
                let u = cand[i * d..(i + 1) * d].to_vec();
                if r < self.opts.polish {
                    self.polish(gp, f_best, u, ei[i])
                } else {
                    (u, ei[i])
                }
            })
            .collect();
        ranked.sort_by(|a, b| b.1.total_cmp(&a.1));
        ranked
            .into_iter()
            .take_while(|(_, e)| *e > 0.0)
            .find(|(u, _)| {
                let x = self.space.to_box(u);
                !self.history.iter().any(|(xo, _)| *xo == x)
            })
            .map_or(fallback, |(u, _)| u)
    }
}

/// `m` points of a random Latin hypercube in `[0, 1]^d` (row-major): in every dimension,
/// each of the `m` equal slices holds exactly one point, at a uniform position within it.
fn latin_hypercube(m: usize, d: usize, rng: &mut Rng) -> Vec<f64> {
    let mut out = vec![0.0; m * d];
    for k in 0..d {
        let mut perm: Vec<usize> = (0..m).collect();
        // Fisher-Yates.
        for i in (1..m).rev() {
            perm.swap(i, rng.below(i + 1));
        }
        for i in 0..m {
            out[i * d + k] = (perm[i] as f64 + rng.uniform()) / m as f64;
        }
    }
    out
}

/// The outcome of [`minimize`].
#[derive(Clone, Debug, PartialEq)]
pub struct BoResult {
    /// Every evaluation in order: point, objective value.
    pub history: Vec<(Vec<f64>, f64)>,
    /// The best observation ([`Optimizer::best`]).
    pub best: Option<(Vec<f64>, f64)>,
    /// The observed point of smallest posterior mean ([`Optimizer::recommend`]).
    pub recommended: Option<(Vec<f64>, f64)>,
    pub warnings: Vec<String>,
}

/// Minimise `f` over `space` with `budget` evaluations in all (the initial design
/// included): ask, evaluate, tell.
pub fn minimize(
    mut f: impl FnMut(&[f64]) -> f64,
    space: Space,
    budget: usize,
    opts: BoOptions,
) -> Result<BoResult, BoError> {
    let mut opt = Optimizer::new(space, opts)?;
    for _ in 0..budget {
        let x = opt.ask();
        let y = f(&x);
        opt.tell(x, y)?;
    }
    let best = opt.best();
    let recommended = opt.recommend();
    Ok(BoResult {
        history: opt.history,
        best,
        recommended,
        warnings: opt.warnings,
    })
}
