//! A bounded limited-memory quasi-Newton minimiser (projected L-BFGS), for the GP marginal
//! likelihood (hyperparameters in log space within box bounds, as scikit-learn's use of
//! L-BFGS-B).
//!
//! Each iteration:
//! 1. the *active set*: variables on a bound whose gradient pushes outwards are held fixed;
//! 2. the L-BFGS two-loop recursion on the free variables (memory pairs restricted to them,
//!    initial scaling `s^T y / y^T y`), then components that would immediately leave the box
//!    from a bound are zeroed; if that is not a descent direction, the memory is dropped and
//!    the projected steepest descent is used;
//! 3. a backtracking line search along the projected path `P(x + t d)` with the Armijo
//!    condition `f(x_t) <= f(x) + c1 g^T (x_t - x)` (Bertsekas' projected Armijo rule),
//!    safeguarded quadratic interpolation; a failed evaluation (non-finite value, e.g. a
//!    covariance that is not positive definite) counts as too long a step and is backtracked
//!    by a factor 4; a first trial that is accepted while the slope along it is still steep
//!    (the curvature condition with `c2 = 0.9` fails) is doubled while the value keeps
//!    falling, so that a step that is too short is not taken for convergence by `ftol`;
//! 4. the pair `(s, y)` is kept only if `s^T y > eps y^T y`, which keeps the implicit
//!    inverse Hessian positive definite.
//!
//! It stops, like scipy's L-BFGS-B with its defaults, when the projected gradient's largest
//! component is below `pgtol`, when the relative decrease `(f_k - f_k+1) / max(|f_k|,
//! |f_k+1|, 1)` falls below `ftol`, or at `max_iter` iterations / `max_evals` evaluations;
//! and, with `xtol > 0`, when the line search has backtracked to a step shorter than `xtol`
//! in every coordinate without a decrease: the resolution the caller needs, below which
//! a function with rounding noise (a GP variance near its signal variance) would otherwise
//! be searched to the last bit.

use std::collections::VecDeque;

/// Stopping rules and memory. The defaults are scipy's L-BFGS-B defaults (as scikit-learn
/// calls it): `maxiter = maxfun = 15000`, `pgtol = 1e-5`, `factr = 1e7` (`ftol = 1e7 eps`),
/// 10 memory pairs.
#[derive(Clone, Debug)]
pub struct Options {
    pub max_iter: usize,
    pub max_evals: usize,
    pub memory: usize,
    pub pgtol: f64,
    pub ftol: f64,
    /// The smallest step worth taking, per coordinate (0: none, as scipy).
    pub xtol: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            max_iter: 15_000,
            max_evals: 15_000,
            memory: 10,
            pgtol: 1e-5,
            ftol: 1e7 * f64::EPSILON,
            xtol: 0.0,
        }
    }
}

/// Why the minimiser stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Projected gradient below `pgtol`: a (constrained) stationary point.
    Converged,
    /// Relative decrease below `ftol`.
    SmallDecrease,
    /// No decrease within steps longer than `xtol`.
    SmallStep,
    /// `max_iter` or `max_evals` reached.
    MaxIterations,
    /// No step along steepest descent decreased the function (at the precision of `f`).
    LineSearchFailed,
    /// The start point could not be evaluated.
    StartFailed,
}

impl Status {
    /// The name a model file records.
    pub fn name(self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::SmallDecrease => "small-decrease",
            Status::SmallStep => "small-step",
            Status::MaxIterations => "max-iterations",
            Status::LineSearchFailed => "line-search-failed",
            Status::StartFailed => "start-failed",
        }
    }
}

/// The result: best point, its value and gradient, counts and the reason for stopping.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub x: Vec<f64>,
    pub f: f64,
    pub grad: Vec<f64>,
    pub iterations: usize,
    pub evaluations: usize,
    pub status: Status,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn dot_masked(a: &[f64], b: &[f64], free: &[bool]) -> f64 {
    let mut s = 0.0;
    for i in 0..a.len() {
        if free[i] {
            s += a[i] * b[i];
        }
    }
    s
}

/// Largest component of the projected gradient step `P(x - g) - x`.
fn projected_gradient_norm(x: &[f64], g: &[f64], lo: &[f64], hi: &[f64]) -> f64 {
    let mut m = 0.0f64;
    for i in 0..x.len() {
        let p = (x[i] - g[i]).clamp(lo[i], hi[i]) - x[i];
        m = m.max(p.abs());
    }
    m
}

/// Minimise `f` over the box `[lo, hi]` starting from `x0` (clamped into the box). `f`
/// returns the value and gradient; a non-finite value marks a point that cannot be
/// evaluated. Bounds may be infinite.
pub fn minimize<F>(f: F, x0: &[f64], lo: &[f64], hi: &[f64], opts: &Options) -> Outcome
where
    F: FnMut(&[f64]) -> (f64, Vec<f64>),
{
    minimize_with_memory(f, x0, lo, hi, opts, &mut Memory::new())
}

/// The curvature pairs `(s, y)` of the L-BFGS recursion, oldest first.
pub type Memory = VecDeque<(Vec<f64>, Vec<f64>)>;

/// [`minimize`] starting from the curvature pairs of an earlier solve of a similar problem
/// (a controller's previous step), which it updates: the first direction is then a
/// quasi-Newton one instead of steepest descent with a unit-length step, which saves the
/// line search's backtracking when the minimum is near the start. A memory that misleads
/// is dropped as within a solve (no descent direction, or a failed line search). Pairs of
/// another dimension are ignored.
pub fn minimize_with_memory<F>(
    mut f: F,
    x0: &[f64],
    lo: &[f64],
    hi: &[f64],
    opts: &Options,
    mem: &mut Memory,
) -> Outcome
where
    F: FnMut(&[f64]) -> (f64, Vec<f64>),
{
    let n = x0.len();
    mem.retain(|(s, y)| s.len() == n && y.len() == n);
    while mem.len() > opts.memory {
        mem.pop_front();
    }
    assert!(lo.len() == n && hi.len() == n, "bounds of the wrong length");
    assert!(
        (0..n).all(|i| lo[i] <= hi[i]),
        "lower bound above upper bound"
    );
    let mut x: Vec<f64> = (0..n).map(|i| x0[i].clamp(lo[i], hi[i])).collect();
    let mut evaluations = 1;
    let (mut fx, mut g) = f(&x);
    if !fx.is_finite() || g.len() != n || g.iter().any(|v| !v.is_finite()) {
        return Outcome {
            x,
            f: fx,
            grad: g,
            iterations: 0,
            evaluations,
            status: Status::StartFailed,
        };
    }
    let mut iterations = 0;
    let mut free = vec![true; n];
    let mut d = vec![0.0; n];
    let mut xt = vec![0.0; n];
    let status = loop {
        if projected_gradient_norm(&x, &g, lo, hi) <= opts.pgtol {
            break Status::Converged;
        }
        if iterations >= opts.max_iter || evaluations >= opts.max_evals {
            break Status::MaxIterations;
        }
        for i in 0..n {
            free[i] = !((x[i] <= lo[i] && g[i] > 0.0) || (x[i] >= hi[i] && g[i] < 0.0));
        }
        let mut steepest = mem.is_empty();
        if !steepest {
            two_loop(mem, &g, &free, &mut d);
            clip_outward(&x, lo, hi, &mut d);
            let gd = dot(&g, &d);
            if gd >= -1e-14 * dot(&g, &g).sqrt() * dot(&d, &d).sqrt() || gd.is_nan() {
                mem.clear();
                steepest = true;
            }
        }
        if steepest {
            for i in 0..n {
                d[i] = if free[i] { -g[i] } else { 0.0 };
            }
            clip_outward(&x, lo, hi, &mut d);
        }
        // Unit step for quasi-Newton directions; a first steepest step of unit length.
        let t0 = if steepest {
            (1.0 / dot(&d, &d).sqrt()).min(1.0)
        } else {
            1.0
        };
        let search = line_search(
            &mut f,
            &x,
            fx,
            &g,
            &d,
            t0,
            lo,
            hi,
            &mut xt,
            opts,
            evaluations,
        );
        evaluations = search.evaluations;
        let Some((ft, gt)) = search.accepted else {
            if search.small_step && (steepest || search.tried) {
                break Status::SmallStep;
            }
            if steepest {
                break Status::LineSearchFailed;
            }
            // The quasi-Newton model misled us: retry from steepest descent.
            mem.clear();
            continue;
        };
        iterations += 1;
        let s: Vec<f64> = (0..n).map(|i| xt[i] - x[i]).collect();
        let y: Vec<f64> = (0..n).map(|i| gt[i] - g[i]).collect();
        let sy = dot(&s, &y);
        if sy > f64::EPSILON * dot(&y, &y) {
            if mem.len() == opts.memory {
                mem.pop_front();
            }
            mem.push_back((s, y));
        }
        let decrease = (fx - ft) / fx.abs().max(ft.abs()).max(1.0);
        x.copy_from_slice(&xt);
        fx = ft;
        g = gt;
        if decrease <= opts.ftol {
            break Status::SmallDecrease;
        }
    };
    Outcome {
        x,
        f: fx,
        grad: g,
        iterations,
        evaluations,
        status,
    }
}

/// `d = -H g` on the free variables (zero elsewhere) by the two-loop recursion, the memory
/// pairs restricted to the free variables (pairs with non-positive restricted curvature
/// are skipped).
fn two_loop(mem: &VecDeque<(Vec<f64>, Vec<f64>)>, g: &[f64], free: &[bool], d: &mut [f64]) {
    let n = g.len();
    let mut q: Vec<f64> = (0..n).map(|i| if free[i] { g[i] } else { 0.0 }).collect();
    let mut coef = Vec::with_capacity(mem.len());
    let mut gamma = None;
    for (s, y) in mem.iter().rev() {
        let sy = dot_masked(s, y, free);
        if sy <= f64::EPSILON * dot_masked(y, y, free) || sy <= 0.0 {
            coef.push(None);
            continue;
        }
        if gamma.is_none() {
            gamma = Some(sy / dot_masked(y, y, free));
        }
        let rho = 1.0 / sy;
        let a = rho * dot_masked(s, &q, free);
        for i in 0..n {
            if free[i] {
                q[i] -= a * y[i];
            }
        }
        coef.push(Some((rho, a)));
    }
    let gamma = gamma.unwrap_or(1.0);
    for v in q.iter_mut() {
        *v *= gamma;
    }
    for ((s, y), c) in mem.iter().zip(coef.iter().rev()) {
        if let Some((rho, a)) = *c {
            let b = rho * dot_masked(y, &q, free);
            for i in 0..n {
                if free[i] {
                    q[i] += (a - b) * s[i];
                }
            }
        }
    }
    for i in 0..n {
        d[i] = if free[i] { -q[i] } else { 0.0 };
    }
}

/// Zero the components that point out of the box from a bound the variable sits on: they
/// would be projected away at once, and keeping them makes `g^T d` overstate the decrease.
fn clip_outward(x: &[f64], lo: &[f64], hi: &[f64], d: &mut [f64]) {
    for i in 0..x.len() {
        if (x[i] <= lo[i] && d[i] < 0.0) || (x[i] >= hi[i] && d[i] > 0.0) {
            d[i] = 0.0;
        }
    }
}

struct Search {
    accepted: Option<(f64, Vec<f64>)>,
    evaluations: usize,
    /// Stopped at a step shorter than `xtol`.
    small_step: bool,
    /// At least one trial was evaluated (a quasi-Newton direction shorter than `xtol`
    /// from the start is the memory's fault, not the function's).
    tried: bool,
}

/// Backtracking along `P(x + t d)`; on success `xt` holds the accepted point.
#[allow(clippy::too_many_arguments)]
fn line_search<F>(
    f: &mut F,
    x: &[f64],
    fx: f64,
    g: &[f64],
    d: &[f64],
    t0: f64,
    lo: &[f64],
    hi: &[f64],
    xt: &mut [f64],
    opts: &Options,
    mut evaluations: usize,
) -> Search
where
    F: FnMut(&[f64]) -> (f64, Vec<f64>),
{
    const C1: f64 = 1e-4;
    const MAX_TRIALS: usize = 40;
    let n = x.len();
    let mut t = t0;
    for trial in 0..MAX_TRIALS {
        if evaluations >= opts.max_evals {
            break;
        }
        for i in 0..n {
            xt[i] = (x[i] + t * d[i]).clamp(lo[i], hi[i]);
        }
        if opts.xtol > 0.0 && (0..n).all(|i| (xt[i] - x[i]).abs() < opts.xtol) {
            return Search {
                accepted: None,
                evaluations,
                small_step: true,
                tried: trial > 0,
            };
        }
        // The predicted first-order change along the (possibly bent) projected path.
        let pred: f64 = (0..n).map(|i| g[i] * (xt[i] - x[i])).sum();
        if xt == x || pred >= 0.0 {
            // The step is below the resolution of x: no further progress possible.
            break;
        }
        evaluations += 1;
        let (ft, gt) = f(xt);
        let ok = ft.is_finite() && gt.len() == n && gt.iter().all(|v| v.is_finite());
        if ok && ft <= fx + C1 * pred {
            let (ft, gt) = if trial == 0 {
                expand(
                    f,
                    x,
                    fx,
                    g,
                    d,
                    t,
                    (ft, gt),
                    lo,
                    hi,
                    xt,
                    opts,
                    &mut evaluations,
                )
            } else {
                (ft, gt)
            };
            return Search {
                accepted: Some((ft, gt)),
                evaluations,
                small_step: false,
                tried: true,
            };
        }
        t = if ok {
            // Minimiser of the quadratic through f(0), slope pred/t at 0 and f(t),
            // kept within [0.1 t, 0.5 t].
            let slope = pred / t;
            let curv = ft - fx - pred;
            let tq = if curv > 0.0 {
                -slope * t * t / (2.0 * curv)
            } else {
                0.5 * t
            };
            tq.clamp(0.1 * t, 0.5 * t)
        } else {
            0.25 * t
        };
    }
    Search {
        accepted: None,
        evaluations,
        small_step: false,
        tried: true,
    }
}

/// The first trial step was accepted but the function still falls steeply along it (the
/// curvature condition `g_t^T s >= C2 g^T s` fails, as along a ridge of the likelihood):
/// doubles the step along the projected path while the value keeps falling and the Armijo
/// condition holds, up to `MAX_EXPAND` times, and leaves the best point in `xt`. Without it
/// a quasi-Newton step that is too short makes a small decrease, which the `ftol` rule
/// takes for convergence (scipy's L-BFGS-B searches for a strong Wolfe point instead).
#[allow(clippy::too_many_arguments)]
fn expand<F>(
    f: &mut F,
    x: &[f64],
    fx: f64,
    g: &[f64],
    d: &[f64],
    mut t: f64,
    (mut ft, mut gt): (f64, Vec<f64>),
    lo: &[f64],
    hi: &[f64],
    xt: &mut [f64],
    opts: &Options,
    evaluations: &mut usize,
) -> (f64, Vec<f64>)
where
    F: FnMut(&[f64]) -> (f64, Vec<f64>),
{
    const C1: f64 = 1e-4;
    const C2: f64 = 0.9;
    const MAX_EXPAND: usize = 10;
    let n = x.len();
    // The slope of the step from x to p as seen by `grad`.
    let slope = |grad: &[f64], p: &[f64]| -> f64 { (0..n).map(|i| grad[i] * (p[i] - x[i])).sum() };
    let mut trial = vec![0.0; n];
    for _ in 0..MAX_EXPAND {
        if slope(&gt, xt) >= C2 * slope(g, xt) || *evaluations >= opts.max_evals {
            break;
        }
        let t2 = 2.0 * t;
        for i in 0..n {
            trial[i] = (x[i] + t2 * d[i]).clamp(lo[i], hi[i]);
        }
        let pred = slope(g, &trial);
        if trial == xt || pred >= 0.0 {
            break;
        }
        *evaluations += 1;
        let (f2, g2) = f(&trial);
        let ok = f2.is_finite() && g2.len() == n && g2.iter().all(|v| v.is_finite());
        if !(ok && f2 < ft && f2 <= fx + C1 * pred) {
            break;
        }
        xt.copy_from_slice(&trial);
        (ft, gt, t) = (f2, g2, t2);
    }
    (ft, gt)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A shallow bowl on a large offset, `1e6 + 1e-5 (x - 100)^2` from 0: the first steepest
    /// step (t = 1 along -g) moves x by 0.002 and lowers the value by 4e-6, a relative 4e-12,
    /// below `ftol`; accepted as it stands, the minimiser stopped there (x = 0.002, "small
    /// decrease"). The step is extended while the slope stays steep, and the minimum is
    /// reached.
    #[test]
    fn a_step_that_is_too_short_is_extended_not_taken_for_convergence() {
        let f = |x: &[f64]| {
            let e = x[0] - 100.0;
            (1e6 + 1e-5 * e * e, vec![2e-5 * e])
        };
        let r = minimize(f, &[0.0], &[-1e3], &[1e3], &Options::default());
        // pgtol 1e-5 holds within 0.5 of it.
        assert!((r.x[0] - 100.0).abs() < 0.5, "{r:?}");
    }

    /// An ill-scaled bowl `sum_i c_i (x_i - m_i)^2` with its minimum at `m`.
    fn bowl(c: &[f64], m: &[f64]) -> impl Fn(&[f64]) -> (f64, Vec<f64>) {
        let (c, m) = (c.to_vec(), m.to_vec());
        move |x: &[f64]| {
            let f = (0..x.len()).map(|i| c[i] * (x[i] - m[i]).powi(2)).sum();
            (
                f,
                (0..x.len()).map(|i| 2.0 * c[i] * (x[i] - m[i])).collect(),
            )
        }
    }

    /// A controller's solves: the same ill-scaled bowl with its minimum moved a little. From
    /// the last solve's curvature pairs the next takes fewer evaluations than from none,
    /// and ends at the same minimum.
    #[test]
    fn the_memory_of_a_similar_solve_saves_evaluations() {
        let c = [400.0, 1.0];
        let opts = Options {
            pgtol: 1e-9,
            ftol: 0.0,
            ..Options::default()
        };
        let (lo, hi) = ([-10.0; 2], [10.0; 2]);
        let mut mem = Memory::new();
        let first =
            minimize_with_memory(bowl(&c, &[0.3, 0.6]), &[0.0; 2], &lo, &hi, &opts, &mut mem);
        assert_eq!(first.status, Status::Converged, "{first:?}");
        assert!(!mem.is_empty());
        let next_min = [0.31, 0.58];
        let cold = minimize(bowl(&c, &next_min), &first.x, &lo, &hi, &opts);
        let warm = minimize_with_memory(bowl(&c, &next_min), &first.x, &lo, &hi, &opts, &mut mem);
        for r in [&cold, &warm] {
            assert_eq!(r.status, Status::Converged, "{r:?}");
            assert!(
                (r.x[0] - 0.31).abs() < 1e-8 && (r.x[1] - 0.58).abs() < 1e-8,
                "{r:?}"
            );
        }
        assert!(
            warm.evaluations < cold.evaluations,
            "warm {} against cold {} evaluations",
            warm.evaluations,
            cold.evaluations
        );
        // A memory of another dimension is ignored, not a panic.
        let mut wrong: Memory = [(vec![1.0; 3], vec![1.0; 3])].into_iter().collect();
        let r = minimize_with_memory(bowl(&c, &next_min), &[0.0; 2], &lo, &hi, &opts, &mut wrong);
        assert_eq!(r.status, Status::Converged, "{r:?}");
    }

    /// A memory from a far steeper problem makes the first quasi-Newton step shorter than
    /// `xtol`: that is the memory's fault, so the solve drops it and goes on, rather than
    /// stopping where it started.
    #[test]
    fn a_misleading_memory_does_not_stop_the_solve_at_its_start() {
        let opts = Options {
            xtol: 1e-5,
            ..Options::default()
        };
        let (lo, hi) = ([-10.0], [10.0]);
        let mut mem = Memory::new();
        minimize_with_memory(bowl(&[1e8], &[1.0]), &[0.0], &lo, &hi, &opts, &mut mem);
        assert!(!mem.is_empty());
        let r = minimize_with_memory(bowl(&[1.0], &[3.0]), &[1.0], &lo, &hi, &opts, &mut mem);
        assert!((r.x[0] - 3.0).abs() < 1e-4, "{r:?}");
    }

    /// An ill-scaled bowl with rounding noise of 1e-7 of its value (above `ftol`, as a GP
    /// variance computed as a difference of large numbers): without `xtol` the line searches
    /// backtrack towards the last bit; with it the solve stops within `xtol` of where the
    /// noise begins, in fewer evaluations.
    #[test]
    fn xtol_stops_the_search_where_rounding_noise_hides_the_decrease() {
        let noisy = |x: &[f64]| {
            let (a, b) = (x[0] - 0.4, x[1] - 0.7);
            let noise = 1e-7 * (1e7 * (x[0] + 2.0 * x[1])).sin();
            (
                1.0 + 300.0 * a * a + b * b + noise,
                vec![600.0 * a, 2.0 * b],
            )
        };
        let (lo, hi) = ([0.0; 2], [1.0; 2]);
        let plain = minimize(noisy, &[0.9, 0.1], &lo, &hi, &Options::default());
        let opts = Options {
            xtol: 1e-5,
            ..Options::default()
        };
        let r = minimize(noisy, &[0.9, 0.1], &lo, &hi, &opts);
        assert_eq!(r.status, Status::SmallStep, "{r:?}");
        // Where the noise (1e-7) outweighs the bowl, |b| < 1e-3 or so.
        assert!(
            (r.x[0] - 0.4).abs() < 1e-3 && (r.x[1] - 0.7).abs() < 3e-3,
            "{r:?} {plain:?}"
        );
        assert!(
            r.evaluations < plain.evaluations,
            "with xtol {} evaluations, without {}",
            r.evaluations,
            plain.evaluations
        );
    }

    fn rosenbrock(x: &[f64]) -> (f64, Vec<f64>) {
        let (a, b) = (x[0], x[1]);
        let f = 100.0 * (b - a * a).powi(2) + (1.0 - a).powi(2);
        let g = vec![
            -400.0 * a * (b - a * a) - 2.0 * (1.0 - a),
            200.0 * (b - a * a),
        ];
        (f, g)
    }

    #[test]
    fn rosenbrock_unbounded() {
        let inf = f64::INFINITY;
        let opts = Options {
            pgtol: 1e-9,
            ftol: 0.0,
            ..Options::default()
        };
        let r = minimize(rosenbrock, &[-1.2, 1.0], &[-inf; 2], &[inf; 2], &opts);
        assert_eq!(r.status, Status::Converged, "{r:?}");
        assert!(
            (r.x[0] - 1.0).abs() < 1e-6 && (r.x[1] - 1.0).abs() < 1e-6,
            "{r:?}"
        );
        assert!(r.iterations < 100, "{r:?}");
    }

    #[test]
    fn rosenbrock_with_active_bound() {
        // With a <= 0.5 the minimum is on the bound: f = 100 (b - a^2)^2 + (1 - a)^2 is
        // minimised over b at b = a^2, leaving (1 - a)^2, decreasing up to a = 0.5. There
        // df/da = -1 < 0 pushes against the bound: the KKT point (0.5, 0.25), f = 0.25.
        let opts = Options {
            pgtol: 1e-9,
            ftol: 0.0,
            ..Options::default()
        };
        for x0 in [[-1.2, 1.0], [0.5, 2.0], [-2.0, -2.0]] {
            let r = minimize(rosenbrock, &x0, &[-5.0, -5.0], &[0.5, 5.0], &opts);
            assert_eq!(r.status, Status::Converged, "{r:?}");
            assert_eq!(r.x[0], 0.5, "{r:?}");
            assert!((r.x[1] - 0.25).abs() < 1e-8, "{r:?}");
            assert!((r.f - 0.25).abs() < 1e-12, "{r:?}");
        }
    }

    #[test]
    fn bounded_quadratic_reaches_the_kkt_point() {
        // f = 1/2 x^T A x - b^T x with A SPD; choose the solution x* (some components on
        // the lower bound, some on the upper, some inside) and a gradient g* satisfying KKT
        // (> 0 at lower, < 0 at upper, 0 inside), then b = A x* - g*. Strict convexity
        // makes x* the unique minimiser.
        let n = 6;
        let mut rng = crate::rng::Rng::new(3);
        let m: Vec<f64> = (0..n * n).map(|_| rng.normal()).collect();
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                a[i * n + j] = (0..n).map(|k| m[i * n + k] * m[j * n + k]).sum::<f64>();
            }
            a[i * n + i] += 0.5;
        }
        let lo = vec![-1.0; n];
        let hi = vec![2.0; n];
        let xs = [-1.0, 2.0, 0.3, -1.0, 1.1, 2.0];
        let gs = [0.7, -1.3, 0.0, 2.0, 0.0, -0.4];
        let b: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| a[i * n + j] * xs[j]).sum::<f64>() - gs[i])
            .collect();
        let f = |x: &[f64]| {
            let ax: Vec<f64> = (0..n)
                .map(|i| (0..n).map(|j| a[i * n + j] * x[j]).sum())
                .collect();
            let v = 0.5 * dot(x, &ax) - dot(&b, x);
            let g = (0..n).map(|i| ax[i] - b[i]).collect();
            (v, g)
        };
        let opts = Options {
            pgtol: 1e-10,
            ftol: 0.0,
            ..Options::default()
        };
        let r = minimize(f, &[0.0; 6], &lo, &hi, &opts);
        assert_eq!(r.status, Status::Converged, "{r:?}");
        for i in 0..n {
            assert!((r.x[i] - xs[i]).abs() < 1e-8, "{i}: {:?}", r.x);
        }
    }

    #[test]
    fn failed_evaluations_are_backtracked() {
        // Below x1 = -0.3 the function cannot be evaluated (like a covariance that stops
        // being positive definite). From (0, 0.5) the first, unit-length steepest-descent
        // step lands at x1 = -0.48: it must be cut back, and the minimum (1, 0) still found.
        let inf = f64::INFINITY;
        let mut failures = 0;
        let f = |x: &[f64]| {
            if x[1] < -0.3 {
                failures += 1;
                return (f64::NAN, vec![]);
            }
            let v = (x[0] - 1.0).powi(2) + 10.0 * x[1] * x[1];
            (v, vec![2.0 * (x[0] - 1.0), 20.0 * x[1]])
        };
        let opts = Options {
            pgtol: 1e-9,
            ftol: 0.0,
            ..Options::default()
        };
        let r = minimize(f, &[0.0, 0.5], &[-inf; 2], &[inf; 2], &opts);
        assert_eq!(r.status, Status::Converged, "{r:?}");
        assert!((r.x[0] - 1.0).abs() < 1e-8 && r.x[1].abs() < 1e-8, "{r:?}");
        assert!(failures > 0, "the test never hit the failing region");
        // With the minimiser beyond the failure boundary, it creeps up on the boundary
        // and never accepts a failed point.
        let g = |x: &[f64]| {
            if x[0] > 0.9 {
                return (f64::NAN, vec![]);
            }
            (
                (x[0] - 1.0).powi(2) + x[1] * x[1],
                vec![2.0 * (x[0] - 1.0), 2.0 * x[1]],
            )
        };
        let r = minimize(g, &[-3.0, 1.0], &[-inf; 2], &[inf; 2], &Options::default());
        assert!(r.f.is_finite() && r.x[0] <= 0.9 && r.x[0] > 0.85, "{r:?}");
        // A start that fails is reported as such.
        let r = minimize(g, &[1.0, 0.0], &[-inf; 2], &[inf; 2], &Options::default());
        assert_eq!(r.status, Status::StartFailed);
    }
}
