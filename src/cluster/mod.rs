//! k-means clustering of the rows of a matrix, and the selection of the rows nearest its
//! centres (thesis section 3.2.2: the training points that spread over the visited state
//! space). Pure numerics on a row-major `&[f64]` matrix: nothing here knows tables or
//! features; `data::subsample` picks the columns and offers it beside random and equidistant
//! selection.
//!
//! The k-means here follows scikit-learn's `KMeans(init='k-means++', n_init=1,
//! algorithm='lloyd')` (greedy k-means++, the same stopping rule) so results are comparable,
//! but runs the Lloyd iterations with Hamerly's bounds, which give the same labels and
//! centres as plain Lloyd while skipping most distance computations once the clustering
//! settles.
//!
//! Speed is a requirement (no slower than scikit-learn on 100 000 x 10 rows, k = 100;
//! `benches/kmeans_sklearn.py` times the reference on the data of [`benchmark_data`]).
//! Single-threaded; the distance kernels work on blocks of rows in vector registers and
//! use AVX2 when the CPU has it, with bit-identical results on every x86-64 machine.

use crate::rng::Rng;
use thiserror::Error;

/// Why rows of a matrix cannot be clustered or selected.
#[derive(Debug, Error, PartialEq)]
pub enum ClusterError {
    #[error("number of points to select must be positive")]
    ZeroPoints,
    #[error("cannot select {k} points from {n_rows} rows")]
    TooManyPoints { k: usize, n_rows: usize },
    #[error("no feature columns to select on")]
    NoColumns,
    #[error("feature matrix has {len} values, not {n_rows} rows x {n_cols} columns")]
    Shape {
        len: usize,
        n_rows: usize,
        n_cols: usize,
    },
    #[error("feature matrix has a non-finite value at row {row}, column {col}")]
    NonFinite { row: usize, col: usize },
}

/// scikit-learn's defaults for `KMeans`.
pub const DEFAULT_MAX_ITER: usize = 300;
pub const DEFAULT_TOL: f64 = 1e-4;

pub fn check_k(n_rows: usize, k: usize) -> Result<(), ClusterError> {
    match k {
        0 => Err(ClusterError::ZeroPoints),
        k if k > n_rows => Err(ClusterError::TooManyPoints { k, n_rows }),
        _ => Ok(()),
    }
}

/// The matrix is `n_rows x n_cols` with at least one column, and `k` rows of it can be
/// chosen.
pub fn check(x: &[f64], n_rows: usize, n_cols: usize, k: usize) -> Result<(), ClusterError> {
    if n_cols == 0 {
        return Err(ClusterError::NoColumns);
    }
    if n_rows.checked_mul(n_cols) != Some(x.len()) {
        return Err(ClusterError::Shape {
            len: x.len(),
            n_rows,
            n_cols,
        });
    }
    check_k(n_rows, k)
}

/// The first non-finite value of the row-major matrix, as an error naming its row and
/// column.
fn check_finite(x: &[f64], n_cols: usize) -> Result<(), ClusterError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(p) => Err(ClusterError::NonFinite {
            row: p / n_cols,
            col: p % n_cols,
        }),
        None => Ok(()),
    }
}

/// Scales each column of the row-major matrix in place to zero mean and unit (population)
/// variance ([`crate::stats::mean_std`]), so that no feature dominates the distances by its
/// units. A constant column becomes 0.
pub fn standardize(x: &mut [f64], n_rows: usize, n_cols: usize) {
    assert_eq!(x.len(), n_rows * n_cols, "standardize: matrix shape");
    if n_rows == 0 {
        return;
    }
    let (mean, std) = crate::stats::column_mean_std(x, n_cols);
    crate::stats::standardize_rows(x, &mean, &std);
}

/// Outcome of [`kmeans`].
#[derive(Debug, Clone, PartialEq)]
pub struct KMeansResult {
    /// `k x n_cols`, row-major.
    pub centres: Vec<f64>,
    /// Index of the nearest centre of each row (consistent with `centres`).
    pub labels: Vec<usize>,
    /// Sum of squared distances of the rows to their centres.
    pub inertia: f64,
    /// Lloyd iterations run (scikit-learn's `n_iter_`).
    pub iterations: usize,
}

/// k-means clustering of the rows of `x` (used as given: [`kmeans_select`] standardises,
/// this does not), as scikit-learn's `KMeans(n_clusters=k, init='k-means++', n_init=1,
/// algorithm='lloyd', max_iter, tol)`:
///
/// - greedy k-means++ initialisation (`2 + floor(ln k)` candidates per centre, keeping the
///   one that lowers the potential most), seeded by `seed`;
/// - Lloyd iterations until the labels no longer change, or the summed squared shift of
///   the centres is at most `tol` times the mean column variance, or `max_iter`;
///   a final assignment so labels match the returned centres;
/// - an empty cluster is re-seeded with the row farthest from its centre (deterministic;
///   rows are only taken from clusters that keep at least one member).
///
/// Deterministic for a seed. Hamerly's bounds skip distance computations that cannot
/// change a label; the result equals plain Lloyd's up to floating-point ties.
pub fn kmeans(
    x: &[f64],
    n_rows: usize,
    n_cols: usize,
    k: usize,
    seed: u64,
    max_iter: usize,
    tol: f64,
) -> Result<KMeansResult, ClusterError> {
    check(x, n_rows, n_cols, k)?;
    check_finite(x, n_cols)?;
    let d = n_cols;
    let init = kmeans_plus_plus(x, d, k, &mut Rng::new(seed));
    let centres = init
        .iter()
        .flat_map(|&i| x[i * d..(i + 1) * d].iter().copied())
        .collect();
    let mut state = Lloyd::new(x, d, centres);
    let tol_abs = tol * mean_variance(x, d);
    let mut iterations = 0;
    let mut strict = false;
    while iterations < max_iter {
        let changed = state.assign();
        let (shift, relocated) = state.update();
        iterations += 1;
        if changed == 0 && !relocated {
            // Same labels as the previous assignment, so the centres did not move either.
            strict = true;
            break;
        }
        if shift <= tol_abs {
            break;
        }
    }
    if !strict {
        state.assign();
    }
    let inertia = state.inertia();
    Ok(KMeansResult {
        centres: state.centres,
        labels: state.labels,
        inertia,
        iterations,
    })
}

/// `k` sorted distinct rows nearest to the k-means centres of the standardised columns of
/// `x` (standardised internally on a copy; see [`kmeans`] for the clustering). Centres are
/// served in order: each takes its nearest row not already taken, so rows stay distinct
/// even when many rows are identical.
pub fn kmeans_select(
    x: &[f64],
    n_rows: usize,
    n_cols: usize,
    k: usize,
    seed: u64,
    max_iter: usize,
    tol: f64,
) -> Result<Vec<usize>, ClusterError> {
    check(x, n_rows, n_cols, k)?;
    // Before standardising, which would spread a non-finite value over its column.
    check_finite(x, n_cols)?;
    let mut z = x.to_vec();
    standardize(&mut z, n_rows, n_cols);
    let result = kmeans(&z, n_rows, n_cols, k, seed, max_iter, tol)?;
    let mut picked = nearest_distinct_rows(&z, n_cols, &result.centres);
    picked.sort_unstable();
    Ok(picked)
}

/// For each centre in order, the nearest row (lowest index on ties) not taken by an earlier
/// centre. One blocked pass finds every centre's nearest row; only centres whose nearest
/// row is already taken scan again.
fn nearest_distinct_rows(x: &[f64], d: usize, centres: &[f64]) -> Vec<usize> {
    let n = x.len() / d;
    let (c_norm, centres_m2) = norms_and_scaled(centres, d);
    let x_norm = row_norms(x, d);
    let best = dispatch(NearestRows {
        x,
        d,
        x_norm: &x_norm,
        centres_m2: &centres_m2,
        c_norm: &c_norm,
    });
    let mut taken = vec![false; n];
    let mut out = Vec::with_capacity(best.len());
    for (c, &(_, mut i)) in centres.chunks_exact(d).zip(&best) {
        if taken[i] {
            let mut bd = f64::INFINITY;
            for (r, row) in x.chunks_exact(d).enumerate() {
                let v = sq_dist(row, c);
                if !taken[r] && v < bd {
                    (bd, i) = (v, r);
                }
            }
        }
        taken[i] = true;
        out.push(i);
    }
    out
}

/// Exact squared distance. Two partial sums: this runs once per row and iteration to
/// tighten bounds, where a single chain of additions would be latency-bound.
fn sq_dist(a: &[f64], b: &[f64]) -> f64 {
    let (mut even, mut odd) = (0.0, 0.0);
    let (mut pa, mut pb) = (a.chunks_exact(2), b.chunks_exact(2));
    for (p, q) in pa.by_ref().zip(pb.by_ref()) {
        even += (p[0] - q[0]) * (p[0] - q[0]);
        odd += (p[1] - q[1]) * (p[1] - q[1]);
    }
    if let ([p], [q]) = (pa.remainder(), pb.remainder()) {
        even += (p - q) * (p - q);
    }
    even + odd
}

fn row_norms(x: &[f64], d: usize) -> Vec<f64> {
    x.chunks_exact(d)
        .map(|r| r.iter().map(|v| v * v).sum())
        .collect()
}

/// Squared norms of the rows of `c`, and `c` times -2: the pieces of
/// `|x - c|^2 = |x|^2 + |c|^2 + x.(-2c)`.
fn norms_and_scaled(c: &[f64], d: usize) -> (Vec<f64>, Vec<f64>) {
    (row_norms(c, d), c.iter().map(|v| -2.0 * v).collect())
}

/// A sum whose rounding does not depend on how the values were computed: four fixed
/// partial sums, which also lets the compiler vectorise it.
fn fixed_order_sum(v: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let mut chunks = v.chunks_exact(4);
    for c in chunks.by_ref() {
        for l in 0..4 {
            acc[l] += c[l];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + chunks.remainder().iter().sum::<f64>()
}

fn mean_variance(x: &[f64], d: usize) -> f64 {
    let n = (x.len() / d) as f64;
    let mut mean = vec![0.0; d];
    for row in x.chunks_exact(d) {
        mean.iter_mut().zip(row).for_each(|(m, v)| *m += v);
    }
    mean.iter_mut().for_each(|m| *m /= n);
    let mut var = 0.0;
    for row in x.chunks_exact(d) {
        var += sq_dist(row, &mean);
    }
    var / (n * d as f64)
}

// ---------------------------------------------------------------------------------------
// Blocked distance kernels. Rows are copied `L` at a time into a feature-major block
// (`block[f * L + l]` is feature `f` of row `l`), and each centre is compared with the
// whole block in loops of fixed trip count `L` over contiguous memory, which the compiler
// turns into packed SIMD with the accumulators in registers. Every lane does the same
// arithmetic in the same order whatever `L` and the vector width, and nothing is fused
// into multiply-adds, so results are bit-identical on every x86-64 machine.

/// A computation over blocks of rows, compiled once per vector width.
trait Blocked {
    type Output;
    /// Must be `#[inline(always)]`, so that it is compiled with the caller's features.
    fn run<const L: usize>(self) -> Self::Output;
}

/// Runs `job` with 256-bit vectors where the CPU has them (2-3x faster than the SSE2
/// baseline that the crate is compiled for), else with the baseline.
fn dispatch<B: Blocked>(job: B) -> B::Output {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2, the only requirement of `dispatch_avx2`.
        return unsafe { dispatch_avx2(job) };
    }
    job.run::<8>()
}

/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn dispatch_avx2<B: Blocked>(job: B) -> B::Output {
    // 16 rows: eight 4-lane accumulators hide the latency of the additions.
    job.run::<16>()
}

/// Copies `len` (1..=L) rows, `row(l)` for lane `l`, into the feature-major `block`,
/// repeating the last row into unused lanes so they hold valid (ignored) values.
#[inline(always)]
fn gather<const L: usize>(
    x: &[f64],
    d: usize,
    len: usize,
    row: impl Fn(usize) -> usize,
    block: &mut [f64],
) {
    for l in 0..L {
        let r = row(l.min(len - 1));
        for (f, &v) in x[r * d..(r + 1) * d].iter().enumerate() {
            block[f * L + l] = v;
        }
    }
}

/// `|c|^2 + x.(-2c)` for the `L` rows of `block`: the squared distance less `|x|^2`.
/// Two partial sums per row (even and odd features) halve the dependency chains.
#[inline(always)]
fn partial_sq_dists<const L: usize>(block: &[f64], c_m2: &[f64], c_norm: f64) -> [f64; L] {
    let mut even = [0.0; L];
    let mut odd = [0.0; L];
    let mut features = block.chunks_exact(2 * L);
    let mut pairs = c_m2.chunks_exact(2);
    for (g, c) in features.by_ref().zip(pairs.by_ref()) {
        let (g0, g1) = g.split_at(L);
        for l in 0..L {
            even[l] += g0[l] * c[0];
            odd[l] += g1[l] * c[1];
        }
    }
    if let [c] = pairs.remainder() {
        let g = features.remainder();
        for l in 0..L {
            even[l] += g[l] * c;
        }
    }
    for l in 0..L {
        even[l] = c_norm + (even[l] + odd[l]);
    }
    even
}

/// Nearest and second-nearest centre of the rows `rows` (the E-step's full scan).
/// Outputs, per row of `rows`: the label and the two smallest values of
/// `|c|^2 - 2 x.c` (add `|x|^2` for squared distances).
struct NearestTwo<'s> {
    x: &'s [f64],
    d: usize,
    rows: &'s [usize],
    centres_m2: &'s [f64],
    c_norm: &'s [f64],
    labels: &'s mut Vec<usize>,
    d1: &'s mut Vec<f64>,
    d2: &'s mut Vec<f64>,
    block: &'s mut Vec<f64>,
    vals: &'s mut Vec<f64>,
}

impl Blocked for NearestTwo<'_> {
    type Output = ();
    #[inline(always)]
    fn run<const L: usize>(self) {
        let d = self.d;
        self.block.resize(d * L, 0.0);
        self.vals.resize(self.c_norm.len() * L, 0.0);
        self.labels.clear();
        self.d1.clear();
        self.d2.clear();
        for chunk in self.rows.chunks(L) {
            gather::<L>(self.x, d, chunk.len(), |l| chunk[l], self.block);
            // All centres first, then the selection: two tight loops keep their state in
            // registers where one fused loop spills.
            let centres = self.centres_m2.chunks_exact(d).zip(self.c_norm);
            for ((c, &cn), v) in centres.zip(self.vals.chunks_exact_mut(L)) {
                v.copy_from_slice(&partial_sq_dists::<L>(self.block, c, cn));
            }
            // The index is kept as f64 so the selection stays in one vector domain.
            let mut best = [0.0; L];
            let mut d1 = [f64::INFINITY; L];
            let mut d2 = [f64::INFINITY; L];
            for (j, v) in self.vals.chunks_exact(L).enumerate() {
                let jf = j as f64;
                // Branch-free; strict `<` keeps the lowest index on ties.
                for l in 0..L {
                    let closer = v[l] < d1[l];
                    d2[l] = if closer {
                        d1[l]
                    } else if v[l] < d2[l] {
                        v[l]
                    } else {
                        d2[l]
                    };
                    d1[l] = if closer { v[l] } else { d1[l] };
                    best[l] = if closer { jf } else { best[l] };
                }
            }
            let len = chunk.len();
            self.labels.extend(best[..len].iter().map(|&b| b as usize));
            self.d1.extend_from_slice(&d1[..len]);
            self.d2.extend_from_slice(&d2[..len]);
        }
    }
}

/// k-means++ trial step: for each candidate centre, the squared distance of every row to
/// its nearest centre if that candidate were added (`min(closest, |x - c|^2)`), into
/// `out[t * n..(t + 1) * n]`.
struct CandidateDists<'s> {
    x: &'s [f64],
    d: usize,
    x_norm: &'s [f64],
    closest: &'s [f64],
    centres_m2: &'s [f64],
    c_norm: &'s [f64],
    out: &'s mut [f64],
    block: &'s mut Vec<f64>,
}

impl Blocked for CandidateDists<'_> {
    type Output = ();
    #[inline(always)]
    fn run<const L: usize>(self) {
        let (d, n) = (self.d, self.x_norm.len());
        self.block.resize(d * L, 0.0);
        for i0 in (0..n).step_by(L) {
            let len = L.min(n - i0);
            gather::<L>(self.x, d, len, |l| i0 + l, self.block);
            let (xn, closest) = (&self.x_norm[i0..i0 + len], &self.closest[i0..i0 + len]);
            let centres = self.centres_m2.chunks_exact(d).zip(self.c_norm);
            for (t, (c, &cn)) in centres.enumerate() {
                let v = partial_sq_dists::<L>(self.block, c, cn);
                let out = &mut self.out[t * n + i0..t * n + i0 + len];
                for (((o, &v), &xn), &cl) in out.iter_mut().zip(&v).zip(xn).zip(closest) {
                    // Clamped: the expansion can round a zero distance to a tiny negative.
                    *o = (xn + v).max(0.0).min(cl);
                }
            }
        }
    }
}

/// Each centre's nearest row (lowest index on ties) and its partial squared distance.
struct NearestRows<'s> {
    x: &'s [f64],
    d: usize,
    x_norm: &'s [f64],
    centres_m2: &'s [f64],
    c_norm: &'s [f64],
}

impl Blocked for NearestRows<'_> {
    type Output = Vec<(f64, usize)>;
    #[inline(always)]
    fn run<const L: usize>(self) -> Vec<(f64, usize)> {
        let (d, n) = (self.d, self.x_norm.len());
        let mut block = vec![0.0; d * L];
        let mut best = vec![(f64::INFINITY, 0usize); self.c_norm.len()];
        for i0 in (0..n).step_by(L) {
            let len = L.min(n - i0);
            gather::<L>(self.x, d, len, |l| i0 + l, &mut block);
            let centres = self.centres_m2.chunks_exact(d).zip(self.c_norm);
            for ((c, &cn), b) in centres.zip(&mut best) {
                let v = partial_sq_dists::<L>(&block, c, cn);
                for (l, (&xn, &v)) in self.x_norm[i0..i0 + len].iter().zip(&v).enumerate() {
                    if xn + v < b.0 {
                        *b = (xn + v, i0 + l);
                    }
                }
            }
        }
        best
    }
}

/// Greedy k-means++ (scikit-learn's `_kmeans_plusplus`): the first centre is a uniformly
/// random row; each further centre is the best of `2 + floor(ln k)` rows drawn with
/// probability proportional to the squared distance to the nearest centre so far, "best"
/// meaning the lowest resulting potential. Returns the chosen row indices (distinct: a
/// row at distance 0 is never drawn while the potential is positive; if it is zero, the
/// lowest unchosen row is taken).
fn kmeans_plus_plus(x: &[f64], d: usize, k: usize, rng: &mut Rng) -> Vec<usize> {
    let n = x.len() / d;
    let trials = 2 + (k as f64).ln() as usize;
    let x_norm = row_norms(x, d);
    let mut chosen = Vec::with_capacity(k);
    let mut is_chosen = vec![false; n];
    let first = rng.below(n);
    let c0 = &x[first * d..(first + 1) * d];
    let mut closest: Vec<f64> = x.chunks_exact(d).map(|r| sq_dist(r, c0)).collect();
    chosen.push(first);
    is_chosen[first] = true;
    let mut cumsum = vec![0.0; n];
    let mut cand_closest = vec![0.0; trials * n];
    let mut cand_rows = vec![0.0; trials * d];
    let mut cands = Vec::with_capacity(trials);
    let mut block = Vec::new();
    while chosen.len() < k {
        let mut total = 0.0;
        for (s, &v) in cumsum.iter_mut().zip(&closest) {
            total += v;
            *s = total;
        }
        cands.clear();
        for _ in 0..trials {
            let r = rng.uniform() * total;
            let i = if total > 0.0 {
                // First row whose cumulative weight exceeds r: never a zero-weight row.
                match cumsum.partition_point(|&s| s <= r) {
                    // r rounded up to the total: take the last row with positive weight.
                    i if i == n => closest.iter().rposition(|&v| v > 0.0).unwrap_or(0),
                    i => i,
                }
            } else {
                is_chosen.iter().position(|&c| !c).unwrap_or(0)
            };
            cands.push(i);
        }
        for (t, &i) in cands.iter().enumerate() {
            cand_rows[t * d..(t + 1) * d].copy_from_slice(&x[i * d..(i + 1) * d]);
        }
        let (c_norm, centres_m2) = norms_and_scaled(&cand_rows, d);
        dispatch(CandidateDists {
            x,
            d,
            x_norm: &x_norm,
            closest: &closest,
            centres_m2: &centres_m2,
            c_norm: &c_norm,
            out: &mut cand_closest,
            block: &mut block,
        });
        let pots: Vec<f64> = cand_closest.chunks_exact(n).map(fixed_order_sum).collect();
        let best = (0..trials).fold(0, |b, t| if pots[t] < pots[b] { t } else { b });
        closest.copy_from_slice(&cand_closest[best * n..(best + 1) * n]);
        let c = cands[best];
        // Exactly zero (the expansion may leave a rounding residue), so never redrawn.
        closest[c] = 0.0;
        chosen.push(c);
        is_chosen[c] = true;
    }
    chosen
}

/// Lloyd iterations with Hamerly's bounds: for each row an upper bound on the distance to
/// its centre and a lower bound on the distance to every other centre. A row whose upper
/// bound is below its lower bound, or below half the distance from its centre to the
/// nearest other centre, cannot change label and is skipped; the others get a full scan.
/// The cluster sums are kept up to date as labels change rather than recomputed (the
/// rounding drift of that is far below anything that could move a label).
struct Lloyd<'a> {
    x: &'a [f64],
    d: usize,
    k: usize,
    /// `k x d`, row-major.
    centres: Vec<f64>,
    /// `usize::MAX` until the first assignment.
    labels: Vec<usize>,
    upper: Vec<f64>,
    lower: Vec<f64>,
    /// Per cluster: sum of its rows (`k x d`) and their number.
    sums: Vec<f64>,
    counts: Vec<usize>,
    x_norm: Vec<f64>,
    // Scratch reused across iterations, so the loop does not allocate.
    c_norm: Vec<f64>,
    centres_m2: Vec<f64>,
    half_gap: Vec<f64>,
    moved: Vec<f64>,
    todo: Vec<usize>,
    scan_labels: Vec<usize>,
    scan_d1: Vec<f64>,
    scan_d2: Vec<f64>,
    block: Vec<f64>,
    vals: Vec<f64>,
}

impl<'a> Lloyd<'a> {
    fn new(x: &'a [f64], d: usize, centres: Vec<f64>) -> Self {
        let n = x.len() / d;
        let k = centres.len() / d;
        Lloyd {
            x,
            d,
            k,
            centres,
            labels: vec![usize::MAX; n],
            upper: vec![f64::INFINITY; n],
            lower: vec![0.0; n],
            sums: vec![0.0; k * d],
            counts: vec![0; k],
            x_norm: row_norms(x, d),
            c_norm: vec![0.0; k],
            centres_m2: vec![0.0; k * d],
            half_gap: vec![0.0; k],
            moved: vec![0.0; k],
            todo: Vec::with_capacity(n),
            scan_labels: Vec::with_capacity(n),
            scan_d1: Vec::with_capacity(n),
            scan_d2: Vec::with_capacity(n),
            block: Vec::new(),
            vals: Vec::new(),
        }
    }

    fn centre(&self, j: usize) -> &[f64] {
        &self.centres[j * self.d..(j + 1) * self.d]
    }

    fn row(&self, i: usize) -> &[f64] {
        &self.x[i * self.d..(i + 1) * self.d]
    }

    /// E-step: every row gets its nearest centre. Returns how many labels changed.
    fn assign(&mut self) -> usize {
        let (d, k) = (self.d, self.k);
        // Half the distance from each centre to its nearest other centre: a row closer
        // than that to its own centre is closer to it than to any other.
        self.half_gap.fill(f64::INFINITY);
        for a in 0..k {
            for b in a + 1..k {
                let h = 0.5 * sq_dist(self.centre(a), self.centre(b)).sqrt();
                self.half_gap[a] = self.half_gap[a].min(h);
                self.half_gap[b] = self.half_gap[b].min(h);
            }
        }
        self.todo.clear();
        for i in 0..self.labels.len() {
            let a = self.labels[i];
            if a != usize::MAX {
                let m = self.half_gap[a].max(self.lower[i]);
                if self.upper[i] <= m {
                    continue;
                }
                // The bounds drift loose as centres move: tighten the upper one first.
                self.upper[i] = sq_dist(self.row(i), self.centre(a)).sqrt();
                if self.upper[i] <= m {
                    continue;
                }
            }
            self.todo.push(i);
        }
        for (j, c) in self.centres.chunks_exact(d).enumerate() {
            self.c_norm[j] = c.iter().map(|v| v * v).sum();
            self.centres_m2[j * d..(j + 1) * d]
                .iter_mut()
                .zip(c)
                .for_each(|(m, v)| *m = -2.0 * v);
        }
        dispatch(NearestTwo {
            x: self.x,
            d,
            rows: &self.todo,
            centres_m2: &self.centres_m2,
            c_norm: &self.c_norm,
            labels: &mut self.scan_labels,
            d1: &mut self.scan_d1,
            d2: &mut self.scan_d2,
            block: &mut self.block,
            vals: &mut self.vals,
        });
        // Whatever rounding the expansion does is below this, so `lower` stays a bound.
        let c_norm_max = self.c_norm.iter().fold(0.0f64, |m, &v| m.max(v));
        let mut changed = 0;
        for (t, &i) in self.todo.iter().enumerate() {
            let (old, new) = (self.labels[i], self.scan_labels[t]);
            let row = &self.x[i * d..(i + 1) * d];
            if old != new {
                if old != usize::MAX {
                    self.counts[old] -= 1;
                    self.sums[old * d..(old + 1) * d]
                        .iter_mut()
                        .zip(row)
                        .for_each(|(s, v)| *s -= v);
                }
                self.counts[new] += 1;
                self.sums[new * d..(new + 1) * d]
                    .iter_mut()
                    .zip(row)
                    .for_each(|(s, v)| *s += v);
                self.labels[i] = new;
                changed += 1;
            }
            // Exact distance for the upper bound: the expansion may round it down.
            self.upper[i] = sq_dist(row, &self.centres[new * d..(new + 1) * d]).sqrt();
            let margin = 1e-12 * (self.x_norm[i] + c_norm_max);
            self.lower[i] = (self.x_norm[i] + self.scan_d2[t] - margin).max(0.0).sqrt();
        }
        changed
    }

    /// M-step: centres become the means of their rows (empty clusters re-seeded), and the
    /// bounds are loosened by how far the centres moved. Returns the summed squared shift
    /// of the centres and whether a cluster had to be re-seeded.
    fn update(&mut self) -> (f64, bool) {
        let d = self.d;
        let relocated = self.relocate_empty();
        let mut shift = 0.0;
        for j in 0..self.k {
            let inv = 1.0 / self.counts[j] as f64;
            let mut m = 0.0;
            for (c, s) in self.centres[j * d..(j + 1) * d]
                .iter_mut()
                .zip(&self.sums[j * d..])
            {
                let new = s * inv;
                m += (new - *c) * (new - *c);
                *c = new;
            }
            shift += m;
            self.moved[j] = m.sqrt();
        }
        // Every other centre came at most max(moved) closer; for rows of the centre that
        // moved most, the runner-up movement suffices.
        let (mut far, mut max1, mut max2) = (0, 0.0f64, 0.0f64);
        for (j, &m) in self.moved.iter().enumerate() {
            if m > max1 {
                (max2, max1, far) = (max1, m, j);
            } else {
                max2 = max2.max(m);
            }
        }
        for ((u, l), &a) in self.upper.iter_mut().zip(&mut self.lower).zip(&self.labels) {
            *u += self.moved[a];
            *l -= if a == far { max2 } else { max1 };
        }
        (shift, relocated)
    }

    /// Re-seeds each empty cluster, in index order, with the row farthest from its
    /// current centre among clusters that keep a member (scikit-learn's rule, made
    /// deterministic by breaking ties on the lower row). Returns whether any was empty.
    fn relocate_empty(&mut self) -> bool {
        let d = self.d;
        let empty: Vec<usize> = (0..self.k).filter(|&j| self.counts[j] == 0).collect();
        if empty.is_empty() {
            return false;
        }
        let dist: Vec<f64> = (0..self.labels.len())
            .map(|i| sq_dist(self.row(i), self.centre(self.labels[i])))
            .collect();
        let mut order: Vec<usize> = (0..self.labels.len()).collect();
        order.sort_by(|&a, &b| dist[b].total_cmp(&dist[a]).then(a.cmp(&b)));
        let mut next = order.into_iter();
        for e in empty {
            // Enough movable rows exist: n >= k rows in at most k - #empty clusters.
            let i = next
                .by_ref()
                .find(|&i| self.counts[self.labels[i]] > 1)
                .expect("k <= n");
            let old = self.labels[i];
            let row = &self.x[i * d..(i + 1) * d];
            self.counts[old] -= 1;
            self.sums[old * d..(old + 1) * d]
                .iter_mut()
                .zip(row)
                .for_each(|(s, v)| *s -= v);
            self.counts[e] = 1;
            self.sums[e * d..(e + 1) * d].copy_from_slice(row);
            self.labels[i] = e;
            // Its bounds referred to the old centre: force a full scan next time.
            (self.upper[i], self.lower[i]) = (f64::INFINITY, 0.0);
        }
        true
    }

    fn inertia(&self) -> f64 {
        (0..self.labels.len())
            .map(|i| sq_dist(self.row(i), self.centre(self.labels[i])))
            .sum()
    }
}

/// Reproducible benchmark input: `n_rows x n_cols` row-major, i.i.d. standard normal
/// values from `Rng::new(seed)` drawn row by row. The speed benchmark writes
/// `benchmark_data(100_000, 10, 0)` as raw little-endian f64 for
/// `benches/kmeans_sklearn.py`, then times `kmeans(&x, 100_000, 10, 100, 0, 300, 1e-4)`.
pub fn benchmark_data(n_rows: usize, n_cols: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    (0..n_rows * n_cols).map(|_| rng.normal()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `per_blob` points around each of `centres` (spread `sd`), blob by blob.
    fn blobs(centres: &[[f64; 2]], per_blob: usize, sd: f64, seed: u64) -> Vec<f64> {
        let mut rng = Rng::new(seed);
        let mut x = Vec::new();
        for c in centres {
            for _ in 0..per_blob {
                x.push(c[0] + sd * rng.normal());
                x.push(c[1] + sd * rng.normal());
            }
        }
        x
    }

    /// Plain Lloyd with brute-force assignment, same stopping rule: the reference the
    /// bounded version must reproduce.
    fn naive_lloyd(
        x: &[f64],
        d: usize,
        mut c: Vec<f64>,
        max_iter: usize,
        tol: f64,
    ) -> (Vec<f64>, Vec<usize>) {
        let n = x.len() / d;
        let k = c.len() / d;
        let nearest = |c: &[f64], r: &[f64]| {
            (0..k).fold((0, f64::INFINITY), |(b, bd), j| {
                let v = sq_dist(r, &c[j * d..(j + 1) * d]);
                if v < bd {
                    (j, v)
                } else {
                    (b, bd)
                }
            })
        };
        let tol_abs = tol * mean_variance(x, d);
        let mut labels = vec![usize::MAX; n];
        for _ in 0..max_iter {
            let new: Vec<usize> = x.chunks_exact(d).map(|r| nearest(&c, r).0).collect();
            let same = new == labels;
            labels = new;
            let mut s = vec![0.0; k * d];
            let mut cnt = vec![0usize; k];
            for (r, &a) in x.chunks_exact(d).zip(&labels) {
                cnt[a] += 1;
                for f in 0..d {
                    s[a * d + f] += r[f];
                }
            }
            let mut shift = 0.0;
            for j in 0..k {
                assert!(cnt[j] > 0, "reference does not handle empty clusters");
                for f in 0..d {
                    let v = s[j * d + f] / cnt[j] as f64;
                    shift += (v - c[j * d + f]).powi(2);
                    c[j * d + f] = v;
                }
            }
            if same || shift <= tol_abs {
                break;
            }
        }
        let labels = x.chunks_exact(d).map(|r| nearest(&c, r).0).collect();
        (c, labels)
    }

    #[test]
    fn recovers_separated_blobs() {
        let truth = [
            [0.0, 0.0],
            [10.0, 0.0],
            [0.0, 10.0],
            [10.0, 10.0],
            [5.0, 20.0],
        ];
        let x = blobs(&truth, 200, 0.5, 3);
        let r = kmeans(&x, 1000, 2, 5, 11, 300, 1e-4).unwrap();
        for (b, c) in truth.iter().enumerate() {
            // The cluster of blob b's first point holds exactly blob b's points.
            let j = r.labels[b * 200];
            assert!(r.labels[b * 200..(b + 1) * 200].iter().all(|&l| l == j));
            assert_eq!(r.labels.iter().filter(|&&l| l == j).count(), 200);
            let centre = &r.centres[j * 2..j * 2 + 2];
            assert!(
                (centre[0] - c[0]).abs() < 0.1 && (centre[1] - c[1]).abs() < 0.1,
                "{centre:?}"
            );
        }
        // Inertia ~ n * d * sd^2.
        assert!(
            (r.inertia / (1000.0 * 2.0 * 0.25) - 1.0).abs() < 0.15,
            "{}",
            r.inertia
        );
        assert!(r.iterations >= 1 && r.iterations < 20);
        assert_eq!(
            r,
            kmeans(&x, 1000, 2, 5, 11, 300, 1e-4).unwrap(),
            "deterministic"
        );
    }

    #[test]
    fn bounded_lloyd_equals_plain_lloyd() {
        let x = benchmark_data(3000, 4, 5);
        for k in [1, 7, 40] {
            let init = kmeans_plus_plus(&x, 4, k, &mut Rng::new(9));
            let c0: Vec<f64> = init
                .iter()
                .flat_map(|&i| x[i * 4..i * 4 + 4].to_vec())
                .collect();
            let (c, labels) = naive_lloyd(&x, 4, c0, 300, 1e-4);
            let r = kmeans(&x, 3000, 4, k, 9, 300, 1e-4).unwrap();
            assert_eq!(r.labels, labels, "k = {k}");
            assert!(
                r.centres.iter().zip(&c).all(|(a, b)| (a - b).abs() < 1e-12),
                "k = {k}"
            );
            let inertia: f64 = x
                .chunks_exact(4)
                .zip(&labels)
                .map(|(r, &a)| sq_dist(r, &c[a * 4..a * 4 + 4]))
                .sum();
            assert!((r.inertia - inertia).abs() < 1e-9 * inertia);
        }
    }

    #[test]
    fn vector_widths_agree_bit_for_bit() {
        // The dispatched path (AVX2 where available, 16 rows a block) against the
        // baseline (8 rows), on an odd feature count and a partial last block.
        let (n, d, k) = (1003, 7, 13);
        let x = benchmark_data(n, d, 6);
        let c = &x[..k * d];
        let (c_norm, centres_m2) = norms_and_scaled(c, d);
        let rows: Vec<usize> = (0..n).rev().step_by(2).collect();
        let scan = |wide: bool| {
            let (mut labels, mut d1, mut d2) = (Vec::new(), Vec::new(), Vec::new());
            let (mut block, mut vals) = (Vec::new(), Vec::new());
            let job = NearestTwo {
                x: &x,
                d,
                rows: &rows,
                centres_m2: &centres_m2,
                c_norm: &c_norm,
                labels: &mut labels,
                d1: &mut d1,
                d2: &mut d2,
                block: &mut block,
                vals: &mut vals,
            };
            if wide {
                dispatch(job)
            } else {
                job.run::<8>()
            }
            (labels, d1, d2)
        };
        assert_eq!(scan(true), scan(false));
        let x_norm = row_norms(&x, d);
        let closest = vec![3.0; n];
        let cands = |wide: bool| {
            let mut out = vec![0.0; k * n];
            let mut block = Vec::new();
            let job = CandidateDists {
                x: &x,
                d,
                x_norm: &x_norm,
                closest: &closest,
                centres_m2: &centres_m2,
                c_norm: &c_norm,
                out: &mut out,
                block: &mut block,
            };
            if wide {
                dispatch(job)
            } else {
                job.run::<8>()
            }
            out
        };
        assert_eq!(cands(true), cands(false));
        let nearest = |wide: bool| {
            let job = NearestRows {
                x: &x,
                d,
                x_norm: &x_norm,
                centres_m2: &centres_m2,
                c_norm: &c_norm,
            };
            if wide {
                dispatch(job)
            } else {
                job.run::<8>()
            }
        };
        assert_eq!(nearest(true), nearest(false));
        // The nearest row of a centre that is a row is that row.
        assert!(nearest(true).iter().enumerate().all(|(j, &(_, i))| i == j));
    }

    #[test]
    fn inertia_never_increases() {
        let x = benchmark_data(2000, 3, 1);
        let init = kmeans_plus_plus(&x, 3, 25, &mut Rng::new(4));
        let c0 = init
            .iter()
            .flat_map(|&i| x[i * 3..i * 3 + 3].to_vec())
            .collect();
        let mut s = Lloyd::new(&x, 3, c0);
        let mut last = f64::INFINITY;
        for it in 0..100 {
            let changed = s.assign();
            let now = s.inertia();
            assert!(
                now <= last * (1.0 + 1e-12),
                "iteration {it}: {now} > {last}"
            );
            last = now;
            if changed == 0 {
                return;
            }
            s.update();
        }
        panic!("did not converge in 100 iterations");
    }

    #[test]
    fn plus_plus_picks_distinct_spread_points() {
        let x = benchmark_data(500, 3, 2);
        for seed in 0..5 {
            let mut c = kmeans_plus_plus(&x, 3, 60, &mut Rng::new(seed));
            c.sort_unstable();
            c.dedup();
            assert_eq!(c.len(), 60);
        }
        // Three tight, far-apart groups: k = 3 takes one point from each.
        let x = blobs(&[[0.0, 0.0], [100.0, 0.0], [0.0, 100.0]], 50, 0.1, 8);
        for seed in 0..10 {
            let mut groups: Vec<usize> = kmeans_plus_plus(&x, 2, 3, &mut Rng::new(seed))
                .iter()
                .map(|i| i / 50)
                .collect();
            groups.sort_unstable();
            assert_eq!(groups, [0, 1, 2], "seed {seed}");
        }
    }

    #[test]
    fn selection_distinct_with_duplicate_rows() {
        // 50 copies of one point plus 10 distinct others: only 11 distinct points for k = 12.
        let mut x = [1.0, 1.0, 1.0].repeat(50);
        for i in 0..10 {
            x.extend([i as f64 * 3.0, -(i as f64), (i * i) as f64]);
        }
        for seed in 0..5 {
            let s = kmeans_select(&x, 60, 3, 12, seed, 300, 1e-4).unwrap();
            assert_eq!(s.len(), 12);
            assert!(s.windows(2).all(|w| w[0] < w[1]), "{s:?}");
            // All 10 distinct points and two of the copies.
            assert_eq!(s.iter().filter(|&&i| i >= 50).count(), 10, "{s:?}");
        }
        // All rows identical.
        let x = vec![2.5; 40];
        assert_eq!(
            kmeans_select(&x, 20, 2, 20, 0, 300, 1e-4).unwrap(),
            (0..20).collect::<Vec<_>>()
        );
    }

    #[test]
    fn empty_clusters_are_reseeded() {
        // Two initial centres on the same point: one cluster is empty after the first
        // assignment and must be re-seeded, and the two groups end up split.
        let x = [0.0, 0.0, 0.1, 10.0, 10.1, 10.2];
        let mut s = Lloyd::new(&x, 1, vec![0.0, 0.0]);
        s.assign();
        assert!(s.update().1);
        while s.assign() != 0 {
            s.update();
        }
        assert_eq!(s.labels[..3], [s.labels[0]; 3]);
        assert_eq!(s.labels[3..], [s.labels[3]; 3]);
        assert_ne!(s.labels[0], s.labels[3]);
    }

    #[test]
    fn standardize_columns() {
        // Column 0 has a large offset, column 1 is constant.
        let mut x: Vec<f64> = (0..100).flat_map(|i| [1e6 + i as f64, 4.0]).collect();
        standardize(&mut x, 100, 2);
        let col = |c: usize| x.iter().skip(c).step_by(2).copied().collect::<Vec<_>>();
        let c0 = col(0);
        let mean = c0.iter().sum::<f64>() / 100.0;
        let var = c0.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 100.0;
        assert!(mean.abs() < 1e-12 && (var - 1.0).abs() < 1e-12);
        assert!(col(1).iter().all(|&v| v == 0.0));
    }

    /// Oracle: scikit-learn 1.9.1 `KMeans(n_clusters=3, init=<the three rows below>,
    /// n_init=1, algorithm='lloyd', tol=1e-4).fit(X)` on X = the 12 points of `SMALL`.
    #[test]
    fn matches_sklearn_from_same_init() {
        const SMALL: [[f64; 2]; 12] = [
            [0.0, 0.0],
            [1.0, 0.5],
            [0.5, 1.2],
            [4.0, 4.0],
            [5.0, 4.5],
            [4.2, 5.1],
            [9.0, 0.0],
            [8.5, 1.0],
            [9.6, 0.4],
            [2.0, 2.0],
            [6.5, 2.5],
            [3.0, 0.5],
        ];
        let x: Vec<f64> = SMALL.iter().flatten().copied().collect();
        let mut s = Lloyd::new(&x, 2, [0.0, 0.0, 1.0, 0.5, 0.5, 1.2].to_vec());
        let tol_abs = 1e-4 * mean_variance(&x, 2);
        let mut it = 0;
        loop {
            let changed = s.assign();
            let (shift, _) = s.update();
            it += 1;
            if changed == 0 || shift <= tol_abs {
                break;
            }
        }
        s.assign();
        // sklearn: inertia_ 18.406166666666664, n_iter_ 5, labels_ [0 0 0 2 2 2 1 1 1 0 1 0],
        // cluster_centers_ [[1.3, 0.84], [8.4, 0.975], [4.4, 4.5333...]].
        assert!(
            (s.inertia() - 18.406166666666664).abs() < 1e-12,
            "{}",
            s.inertia()
        );
        assert_eq!(it, 5);
        assert_eq!(s.labels, [0, 0, 0, 2, 2, 2, 1, 1, 1, 0, 1, 0]);
        let want = [1.3, 0.84, 8.4, 0.975, 4.4, 13.6 / 3.0];
        assert!(
            s.centres
                .iter()
                .zip(want)
                .all(|(a, b)| (a - b).abs() < 1e-12),
            "{:?}",
            s.centres
        );
    }
}
