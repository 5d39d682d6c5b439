//! The log marginal likelihood of a GP and its gradient with respect to the log
//! hyperparameters (thesis 3.2.1: "the hyperparameters are optimized by maximizing the
//! marginal likelihood p(y|X)"; Rasmussen & Williams Eqs. 5.8-5.9):
//!
//! `log p(y|X) = -1/2 y^T alpha - sum_i log L_ii - n/2 log 2 pi`, `alpha = K^-1 y`,
//! `K = L L^T`, and `d log p / d theta = 1/2 tr((alpha alpha^T - K^-1) dK/dtheta)`.
//!
//! `K^-1` comes from the Cholesky factor (`L^-T L^-1`, by column blocks on faer's
//! triangular kernels). `W = alpha alpha^T - K^-1` is never stored: one pass over the lower
//! triangle recomputes each kernel value and its lengthscale slope and contracts them with
//! `W`, so memory stays at two n x n buffers and the work at O(n^2 D) besides the O(n^3)
//! factorisation and inverse (about n^3 flops in all).
//!
//! Determinism: pairwise passes are split into a fixed set of column blocks that depends on
//! `n` only; threads take blocks, and the blocks' partial sums are added in block order.
//! The inverse goes by fixed column blocks, each computed sequentially. The Cholesky factor
//! uses faer's parallel kernel, whose result a test checks to be bitwise the sequential
//! one. So no result depends on scheduling or the number of threads.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch};
use faer::linalg::matmul::triangular::BlockStructure;
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{Accum, MatMut, MatRef, Par};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use super::kernel::{fill_lower_column, gradient_column, scaled_dim_major, Kernel};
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

/// Hardware threads (at least 1).
pub(crate) fn available_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |t| t.get())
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

/// Columns per block of the inverse: blocks are computed independently (each with faer's
/// sequential kernels), so threads can share them without changing a bit of the result.
const INVERSE_BLOCK: usize = 128;

/// Run `work(k, part)` for every part, on up to `threads` threads taking the next part as
/// they become free (block sizes differ a lot in the triangular algorithms below).
fn for_parts_dynamic<W>(parts: Vec<&mut [f64]>, threads: usize, work: W)
where
    W: Fn(usize, &mut [f64]) + Sync,
{
    if threads <= 1 || parts.len() <= 1 {
        for (k, p) in parts.into_iter().enumerate() {
            work(k, p);
        }
        return;
    }
    let slots: Vec<Mutex<Option<&mut [f64]>>> =
        parts.into_iter().map(|p| Mutex::new(Some(p))).collect();
    let next = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..threads.min(slots.len()) {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(slot) = slots.get(k) else { break };
                let part = slot.lock().unwrap().take().unwrap();
                work(k, part);
            });
        }
    });
}

/// `K^-1 = L^-T L^-1` (lower triangle, into `a`) from the Cholesky factor `L` in `a`,
/// using `b` (n x n) for `L^-1`. Both steps go by blocks of `INVERSE_BLOCK` columns:
/// `L^-1[c0.., block] = L[c0.., c0..]^-1 I[c0.., block]` (a triangular solve), then
/// `K^-1[c0.., block] = L^-1[c0.., c0..]^T L^-1[c0.., block]` (a triangular product); the
/// zero structure of `L^-1` lets each block start at row `c0`. About n^3/3 flops each, like
/// LAPACK's trtri + lauum, but parallel over blocks with a fixed order inside each.
fn spd_inverse_from_factor(a: &mut [f64], b: &mut [f64], n: usize, threads: usize) {
    let w = INVERSE_BLOCK;
    {
        let l = &*a;
        for_parts_dynamic(b.chunks_mut(n * w).collect(), threads, |k, cols| {
            let (c0, wk) = (k * w, cols.len() / n);
            let m = n - c0;
            for t in 0..wk {
                let col = &mut cols[t * n..(t + 1) * n];
                col[c0..].fill(0.0);
                col[c0 + t] = 1.0;
            }
            let lsub = MatRef::from_column_major_slice_with_stride(&l[c0 * n + c0..], m, m, n);
            let rhs = MatMut::from_column_major_slice_with_stride_mut(&mut cols[c0..], m, wk, n);
            solve_lower_triangular_in_place(lsub, rhs, Par::Seq);
            clear_upper_simd_state();
        });
    }
    let linv = &*b;
    for_parts_dynamic(a.chunks_mut(n * w).collect(), threads, |k, cols| {
        let (c0, wk) = (k * w, cols.len() / n);
        let m = n - c0;
        let sub = MatRef::from_column_major_slice_with_stride(&linv[c0 * n + c0..], m, m, n);
        let rhs = MatRef::from_column_major_slice_with_stride(&linv[c0 * n + c0..], m, wk, n);
        let dst = MatMut::from_column_major_slice_with_stride_mut(&mut cols[c0..], m, wk, n);
        // The rectangular rhs is exact: above its diagonal the solve left zeros.
        faer::linalg::matmul::triangular::matmul(
            dst,
            BlockStructure::Rectangular,
            Accum::Replace,
            sub.transpose(),
            BlockStructure::TriangularUpper,
            rhs,
            BlockStructure::Rectangular,
            1.0,
            Par::Seq,
        );
        clear_upper_simd_state();
    });
}

/// Clear the upper halves of the vector registers after faer's AVX-512 kernels
/// (`vzeroupper`): some of them return with the upper state dirty, and then every SSE
/// instruction of the (baseline x86-64) code that follows pays a state-transition penalty.
#[inline]
pub(crate) fn clear_upper_simd_state() {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU supports AVX (checked above); vzeroupper only clears the
            // upper register halves, which no live Rust value occupies between calls.
            unsafe { zeroupper() }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn zeroupper() {
    std::arch::x86_64::_mm256_zeroupper();
}

/// Reusable n x n buffers for repeated likelihood evaluations during a fit.
pub(crate) struct Workspace {
    n: usize,
    /// Threads for the pairwise passes (1 below `PARALLEL_MIN_N` points).
    threads: usize,
    /// K, then its Cholesky factor L, then K^-1 (lower triangles, column-major).
    pub(crate) a: Vec<f64>,
    /// L^-1 (lower triangle).
    b: Vec<f64>,
}

impl Workspace {
    /// Buffers for `n` points; evaluations may use up to `threads` threads.
    pub(crate) fn new(n: usize, threads: usize) -> Self {
        let mut ws = Workspace {
            n,
            threads: 1,
            a: vec![0.0; n * n],
            b: Vec::new(),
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
pub(crate) fn factor(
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
        for j in c0..c1 {
            let col = &mut cols[(j - c0) * n..(j - c0 + 1) * n];
            fill_lower_column(kernel, &z, n, d, j, sf2, diag, &mut col[j..]);
        }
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
    clear_upper_simd_state();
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
    clear_upper_simd_state();
    v
}

/// LML (and optionally its gradient, order: log lengthscales, log signal variance, log
/// noise variance) at `hyper` for normalised targets `y`, `jitter` added to the diagonal.
/// On return `ws.a` holds the Cholesky factor if `grad` is false, `K^-1` otherwise.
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
    // K^-1 = L^-T L^-1 into the lower triangle of `a` (L is no longer needed).
    ws.b.resize(n * n, 0.0);
    spd_inverse_from_factor(&mut ws.a, &mut ws.b, n, threads);
    clear_upper_simd_state();
    let sf2 = hyper.log_signal_var.exp();
    let sn2 = hyper.log_noise_var.exp();
    let alpha_ref = &alpha;
    let z_ref = &z;
    let parts = for_column_blocks(&mut ws.a, n, threads, |c0, c1, cols| {
        // acc: lengthscales, signal (off-diagonal), then the trace of W.
        let mut acc = vec![0.0; d + 2];
        let mut buf = vec![0.0; 2 * n];
        for j in c0..c1 {
            let col = &cols[(j - c0) * n..(j - c0 + 1) * n];
            let wjj = gradient_column(
                kernel,
                z_ref,
                n,
                d,
                j,
                sf2,
                alpha_ref,
                &col[j..],
                &mut acc[..d + 1],
                &mut buf,
            );
            acc[d + 1] += wjj;
        }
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
