//! The log marginal likelihood of a GP and its gradient with respect to the log
//! hyperparameters (thesis 3.2.1: "the hyperparameters are optimized by maximizing the
//! marginal likelihood p(y|X)"; Rasmussen & Williams Eqs. 5.8-5.9):
//!
//! `log p(y|X) = -1/2 y^T alpha - sum_i log L_ii - n/2 log 2 pi`, `alpha = K^-1 y`,
//! `K = L L^T`, and `d log p / d theta = 1/2 tr((alpha alpha^T - K^-1) dK/dtheta)`.
//!
//! `K^-1` comes from the Cholesky factor (`L^-T L^-1`, faer's triangular inverse and
//! product). `W = alpha alpha^T - K^-1` is never stored: one pass over the lower
//! triangle recomputes each kernel value and its lengthscale slope and contracts them with
//! `W`, so memory stays at three n x n buffers and the work at O(n^2 D) besides the O(n^3)
//! factorisation and inverse (about n^3 flops in all).
//!
//! Determinism: pairwise passes are split into a fixed set of column blocks that depends on
//! `n` only; threads take blocks, and the blocks' partial sums are added in block order.
//! The Cholesky factor and the inverse use faer's parallel kernels, which split the work
//! without changing any element's order of operations: a test checks their results to be
//! bitwise the sequential ones. So no result depends on scheduling or the number of threads.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch};
use faer::linalg::cholesky::llt::inverse::{inverse, inverse_scratch};
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{MatMut, MatRef, Par};

use super::fpenv::{self, Flushed};
use super::kernel::{fill_lower_columns, gradient_columns, scaled_dim_major, Kernel};
use super::{GpError, Hyper};

/// Below this many points an evaluation runs on one thread: measured on 2 cores, two
/// threads were slower at n = 300 and 500 and faster from about 700 on (1.5x at 1000,
/// 1.7x at 2000).
const PARALLEL_MIN_N: usize = 640;

/// faer's parallelism for the Cholesky factorisation with `threads` threads. faer's parallel
/// Cholesky splits the work without changing any element's order of operations: its
/// factor is bitwise the sequential one (checked by a test), so the number of threads,
/// which varies as optimiser starts finish, never changes a result. (faer's parallel
/// solve of a single vector does reorder its sums; solves stay sequential.)
pub(crate) fn faer_par(n: usize, threads: usize) -> Par {
    if threads > 1 && n >= PARALLEL_MIN_N {
        Par::rayon(threads)
    } else {
        Par::Seq
    }
}

/// Column blocks `[c0, c1)` of the lower triangle of equal work (`n - j` per column), their
/// number and boundaries a function of `n` alone.
fn column_blocks(n: usize) -> Vec<(usize, usize)> {
    let nb = n.div_ceil(64).clamp(1, 32);
    let total = (n * (n + 1) / 2) as f64;
    let mut blocks = Vec::with_capacity(nb);
    let mut start = 0;
    let mut done = 0.0;
    for b in 1..=nb {
        let target = total * b as f64 / nb as f64;
        let mut end = start;
        while end < n && (b == nb || done + ((n - end) as f64) <= target) {
            done += (n - end) as f64;
            end += 1;
        }
        if end > start {
            blocks.push((start, end));
        }
        start = end;
    }
    blocks
}

/// Run `work` on every block (given its column range and the mutable columns of `buf`,
/// an n x n column-major matrix) on up to `threads` threads; results in block order.
fn for_column_blocks<R, W>(buf: &mut [f64], n: usize, threads: usize, work: W) -> Vec<R>
where
    R: Send,
    W: Fn(usize, usize, &mut [f64]) -> R + Sync,
{
    let blocks = column_blocks(n);
    let mut parts: Vec<(usize, usize, &mut [f64])> = Vec::with_capacity(blocks.len());
    let mut rest = buf;
    for &(c0, c1) in &blocks {
        let (head, tail) = rest.split_at_mut((c1 - c0) * n);
        parts.push((c0, c1, head));
        rest = tail;
    }
    if threads <= 1 || parts.len() <= 1 {
        return parts.into_iter().map(|(a, b, s)| work(a, b, s)).collect();
    }
    let nb = parts.len();
    let mut per_thread: Vec<Vec<(usize, usize, usize, &mut [f64])>> =
        (0..threads).map(|_| Vec::new()).collect();
    for (idx, (a, b, s)) in parts.into_iter().enumerate() {
        per_thread[idx % threads].push((idx, a, b, s));
    }
    let work = &work;
    let mut results: Vec<Option<R>> = (0..nb).map(|_| None).collect();
    std::thread::scope(|scope| {
        let handles: Vec<_> = per_thread
            .into_iter()
            .map(|jobs| {
                scope.spawn(move || {
                    let _f = Flushed::new();
                    jobs.into_iter()
                        .map(|(idx, a, b, s)| (idx, work(a, b, s)))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        for h in handles {
            for (idx, r) in h.join().expect("GP worker thread panicked") {
                results[idx] = Some(r);
            }
        }
    });
    results.into_iter().map(|r| r.unwrap()).collect()
}

/// Reusable n x n buffers for repeated likelihood evaluations during a fit.
pub(crate) struct Workspace {
    n: usize,
    /// Threads for the pairwise passes (1 below `PARALLEL_MIN_N` points).
    threads: usize,
    /// K, then its Cholesky factor L (lower triangle, column-major).
    pub(crate) a: Vec<f64>,
    /// K^-1 (lower triangle), when the gradient is asked for.
    b: Vec<f64>,
    /// faer's scratch for the inverse (L^-1), kept between evaluations: allocating and
    /// touching n^2 fresh values each time cost a few percent at n = 2000.
    scratch: Option<MemBuffer>,
}

impl Workspace {
    /// Buffers for `n` points; evaluations may use up to `threads` threads.
    pub(crate) fn new(n: usize, threads: usize) -> Self {
        let mut ws = Workspace {
            n,
            threads: 1,
            a: vec![0.0; n * n],
            b: Vec::new(),
            scratch: None,
        };
        ws.set_threads(threads);
        ws
    }

    /// Threads for the following evaluations (1 below `PARALLEL_MIN_N` points).
    pub(crate) fn set_threads(&mut self, threads: usize) {
        self.threads = if self.n < PARALLEL_MIN_N {
            1
        } else {
            threads.max(1)
        };
    }
}

/// The kernel matrix with `sn2 + jitter` on the diagonal, factorised in place into its
/// lower Cholesky factor in `ws.a`. Returns `Err(())` when it is not positive definite.
#[allow(clippy::too_many_arguments)]
fn factor(
    ws: &mut Workspace,
    x: &[f64],
    n: usize,
    d: usize,
    kernel: Kernel,
    hyper: &Hyper,
    jitter: f64,
) -> Result<Vec<f64>, ()> {
    debug_assert_eq!(ws.n, n);
    let (threads, par) = (ws.threads, faer_par(n, ws.threads));
    let ls: Vec<f64> = hyper.log_lengthscale.iter().map(|v| v.exp()).collect();
    let z = scaled_dim_major(x, n, d, &ls);
    let sf2 = hyper.log_signal_var.exp();
    let diag = hyper.log_noise_var.exp() + jitter;
    for_column_blocks(&mut ws.a, n, threads, |c0, c1, cols| {
        fill_lower_columns(kernel, &z, n, d, c0, c1, sf2, diag, cols)
    });
    let mut mem = MemBuffer::new(cholesky_in_place_scratch::<f64>(n, par, Default::default()));
    let a = MatMut::from_column_major_slice_mut(&mut ws.a, n, n);
    cholesky_in_place(
        a,
        Default::default(),
        par,
        MemStack::new(&mut mem),
        Default::default(),
    )
    .map_err(|_| ())?;
    crate::par::clear_upper_simd_state();
    // A factor that "succeeded" on a matrix with non-finite entries is useless too.
    if (0..n).any(|i| !ws.a[i * n + i].is_finite()) {
        return Err(());
    }
    Ok(z)
}

/// `K^-1 y` from the factor in `a` (lower triangle).
pub(crate) fn solve(a: &[f64], n: usize, y: &[f64], par: Par) -> Vec<f64> {
    let l = MatRef::from_column_major_slice(a, n, n);
    let mut v = y.to_vec();
    let rhs = MatMut::from_column_major_slice_mut(&mut v, n, 1);
    solve_lower_triangular_in_place(l, rhs, par);
    let rhs = MatMut::from_column_major_slice_mut(&mut v, n, 1);
    solve_upper_triangular_in_place(l.transpose(), rhs, par);
    crate::par::clear_upper_simd_state();
    v
}

/// LML (and optionally its gradient, order: log lengthscales, log signal variance, log
/// noise variance) at `hyper` for normalised targets `y`, `jitter` added to the diagonal.
/// On return `ws.a` holds the Cholesky factor.
#[allow(clippy::too_many_arguments)]
pub(crate) fn evaluate(
    ws: &mut Workspace,
    x: &[f64],
    n: usize,
    d: usize,
    y: &[f64],
    kernel: Kernel,
    hyper: &Hyper,
    jitter: f64,
    grad: bool,
) -> Result<(f64, Vec<f64>, Vec<f64>), GpError> {
    // Subnormals flushed to zero on every thread taking part (`fpenv`).
    let par = faer_par(n, ws.threads);
    fpenv::run(par, || {
        evaluate_flushed(ws, x, n, d, y, kernel, hyper, jitter, grad)
    })
}

fn evaluate_flushed(
    ws: &mut Workspace,
    x: &[f64],
    n: usize,
    d: usize,
    y: &[f64],
    kernel: Kernel,
    hyper: &Hyper,
    jitter: f64,
    grad: bool,
) -> Result<(f64, Vec<f64>, Vec<f64>), GpError> {
    let z = factor(ws, x, n, d, kernel, hyper, jitter).map_err(|_| GpError::NotPositiveDefinite)?;
    let threads = ws.threads;
    // O(n^2): sequential (faer's parallel solve of one vector reorders its sums).
    let alpha = solve(&ws.a, n, y, Par::Seq);
    let logdet_half: f64 = (0..n).map(|i| ws.a[i * n + i].ln()).sum();
    let fit: f64 = y.iter().zip(&alpha).map(|(a, b)| a * b).sum();
    let lml = -0.5 * fit - logdet_half - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
    if !lml.is_finite() {
        return Err(GpError::NotPositiveDefinite);
    }
    if !grad {
        return Ok((lml, Vec::new(), alpha));
    }
    // K^-1 = L^-T L^-1 (lower triangle) into `b`, by faer's triangular inverse and
    // triangular product (LAPACK's trtri + lauum, n^3 / 3 flops each).
    let par = faer_par(n, threads);
    ws.b.resize(n * n, 0.0);
    {
        let mem = ws
            .scratch
            .get_or_insert_with(|| MemBuffer::new(inverse_scratch::<f64>(n, par)));
        let l = MatRef::from_column_major_slice(&ws.a, n, n);
        let out = MatMut::from_column_major_slice_mut(&mut ws.b, n, n);
        inverse(out, l, par, MemStack::new(mem));
    }
    crate::par::clear_upper_simd_state();
    let sf2 = hyper.log_signal_var.exp();
    let sn2 = hyper.log_noise_var.exp();
    let alpha_ref = &alpha;
    let z_ref = &z;
    let parts = for_column_blocks(&mut ws.b, n, threads, |c0, c1, cols| {
        // acc: lengthscales, signal (off-diagonal), then the trace of W.
        let mut acc = vec![0.0; d + 2];
        let mut buf = vec![0.0; 2 * n];
        acc[d + 1] = gradient_columns(
            kernel,
            z_ref,
            n,
            d,
            c0,
            c1,
            sf2,
            alpha_ref,
            cols,
            &mut acc[..d + 1],
            &mut buf,
        );
        acc
    });
    let mut acc = vec![0.0; d + 2];
    for p in parts {
        for (a, v) in acc.iter_mut().zip(p) {
            *a += v;
        }
    }
    // Off-diagonal sums ran over i > j only: by symmetry they are half of sum_{i != j},
    // exactly the 1/2 of the trace formula. The diagonal terms get their 1/2 here; the
    // lengthscale derivatives vanish on the diagonal.
    let tr_w = acc[d + 1];
    let mut g = acc[..d].to_vec();
    g.push(acc[d] + 0.5 * sf2 * tr_w);
    g.push(0.5 * sn2 * tr_w);
    Ok((lml, g, alpha))
}
