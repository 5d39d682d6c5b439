//! Stationary ARD covariance functions and the pairwise passes over the training set that the
//! marginal likelihood needs.
//!
//! With inputs scaled per dimension, `z = x / l`, both kernels depend on one number,
//! `r^2 = sum_d (z_ad - z_bd)^2`:
//!
//! - squared exponential (thesis Eq. 3.8): `k = sf2 exp(-r^2 / 2)`;
//! - Matérn 5/2 (thesis Eq. 2.11): `k = sf2 (1 + sqrt(5) r + 5/3 r^2) exp(-sqrt(5) r)`.
//!
//! Eq. 2.11 writes the signal and noise variances as `sigma_f`, `sigma_n`; they multiply the
//! correlation and the identity exactly as `sigma_f^2`, `sigma_n^2` do in Eq. 3.8, so both
//! kernels here are parameterised by variances (`sf2`, `sn2`), as scikit-learn's
//! `ConstantKernel * RBF/Matern + WhiteKernel` is.
//!
//! The derivative with respect to a log lengthscale is `g(r^2) (z_ad - z_bd)^2` with
//! `g = k` (SE) and `g = 5/3 sf2 (1 + sqrt(5) r) exp(-sqrt(5) r)` (Matérn 5/2), which lets the
//! gradient pass contract `W = alpha alpha^T - K^-1` with each `dK/dlog l_d` on the fly,
//! without the n x n x D tensor scikit-learn builds.
//!
//! The pairwise passes are written to vectorise: a branch-free `exp` ([`exp_nonpositive`],
//! within 2 ulp of libm's), selects instead of branches, and sums in a fixed number of
//! explicit lanes; they are compiled for AVX2 as well as the baseline and chosen at run time
//! (the same bits either way).

use serde::{Deserialize, Serialize};

/// The covariance function of a GP.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Kernel {
    /// Squared exponential with ARD lengthscales (thesis Eq. 3.8), scikit-learn's `RBF`.
    #[default]
    #[serde(rename = "se")]
    SquaredExp,
    /// Matérn nu = 5/2 with ARD lengthscales (thesis Eq. 2.11), scikit-learn's
    /// `Matern(nu=2.5)`.
    #[serde(rename = "matern52")]
    Matern52,
}

/// Beyond these distances the correlation is below 1e-30 and is set to exactly 0 (SE:
/// `r^2 > 138`, Matérn: `sqrt(5) r > 80`). Within the hyperparameter bounds (signal and
/// noise variances in [1e-5, 1e5]) such entries change no likelihood or prediction beyond
/// about 1e-13 relative, but products of a few of them are subnormal numbers, on which the
/// factorisation and inverse run many times slower (met along the paths of random
/// optimiser restarts: a 1.2x faster fit at N = 500 in the benchmark).
const SE_MAX_R2: f64 = 138.0;
const MATERN_MAX_A: f64 = 80.0;

impl Kernel {
    /// The covariance at scaled squared distance `r2`, signal variance `sf2` (no noise term).
    #[inline(always)]
    pub fn eval(self, r2: f64, sf2: f64) -> f64 {
        // Branch-free (selects), so that the pairwise loops vectorise.
        match self {
            Kernel::SquaredExp => {
                let k = sf2 * exp_nonpositive(-0.5 * r2);
                if r2 <= SE_MAX_R2 {
                    k
                } else {
                    0.0
                }
            }
            Kernel::Matern52 => {
                let a = (5.0 * r2).sqrt();
                let k = sf2 * (1.0 + a + a * a / 3.0) * exp_nonpositive(-a);
                if a <= MATERN_MAX_A {
                    k
                } else {
                    0.0
                }
            }
        }
    }

    /// The covariance and `g` with `dk/dlog l_d = g (z_ad - z_bd)^2` (module docs). The
    /// same `g` gives the slope in an input: `dk/dx_ad = -g (x_ad - x_bd) / l_d^2`.
    #[inline(always)]
    pub(crate) fn eval_with_slope(self, r2: f64, sf2: f64) -> (f64, f64) {
        match self {
            Kernel::SquaredExp => {
                let k = sf2 * exp_nonpositive(-0.5 * r2);
                let k = if r2 <= SE_MAX_R2 { k } else { 0.0 };
                (k, k)
            }
            Kernel::Matern52 => {
                let a = (5.0 * r2).sqrt();
                let e = sf2 * exp_nonpositive(-a);
                let e = if a <= MATERN_MAX_A { e } else { 0.0 };
                (e * (1.0 + a + a * a / 3.0), e * (1.0 + a) * (5.0 / 3.0))
            }
        }
    }

    /// Name as written in model files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::SquaredExp => "se",
            Kernel::Matern52 => "matern52",
        }
    }
}

/// `e^x` for `x <= 0`, to about 2 ulp, without branches or calls, so that a loop over it
/// vectorises (the libm `exp` is a scalar call, which was half the time of the pairwise
/// passes). Below -700 it returns `e^-700` and above 0 it returns 1 (the kernels cut off
/// long before either); NaN gives NaN.
///
/// Cody-Waite reduction `x = n ln 2 + r`, `|r| <= ln 2 / 2` (`n` rounded to nearest by the
/// 1.5 * 2^52 shift, `ln 2` split in a 32-bit head, exact times `n`, and a tail), the
/// degree-13 Taylor polynomial of `e^r` (truncation below 5e-18 relative), and `2^n` built
/// in the exponent bits.
#[inline(always)]
pub(crate) fn exp_nonpositive(x: f64) -> f64 {
    const SHIFT: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52
                                                // fdlibm's split of ln 2: 32 significant bits, then the rest.
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    // 1/k!, k = 13 down to 2.
    const C: [f64; 12] = [
        1.0 / 6_227_020_800.0,
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
    ];
    // Clamped into [-700, 0]; NaN passes through (to a NaN result).
    let x = if x < -700.0 { -700.0 } else { x };
    let x = if x > 0.0 { 0.0 } else { x };
    let t = x * std::f64::consts::LOG2_E + SHIFT;
    let nf = t - SHIFT;
    let r = (x - nf * LN2_HI) - nf * LN2_LO;
    let mut p = C[0];
    for c in &C[1..] {
        p = p * r + c;
    }
    let p = (p * r + 1.0) * r + 1.0;
    // The low bits of `t` hold n (two's complement); n + 1023 in [1, 2046] is the biased
    // exponent of 2^n.
    let scale = f64::from_bits(t.to_bits().wrapping_add(1023) << 52);
    p * scale
}

/// A kernel name that names no kernel.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("unknown kernel {0:?} (expected se or matern52)")]
pub struct UnknownKernel(pub String);

impl std::str::FromStr for Kernel {
    type Err = UnknownKernel;
    fn from_str(s: &str) -> Result<Self, UnknownKernel> {
        match s {
            "se" | "rbf" => Ok(Kernel::SquaredExp),
            "matern52" => Ok(Kernel::Matern52),
            _ => Err(UnknownKernel(s.to_string())),
        }
    }
}

/// Inputs divided by their lengthscales, stored dimension-major (`z[k * n + i]`) so that the
/// pairwise loops run over contiguous memory and vectorise over points.
pub(crate) fn scaled_dim_major(x: &[f64], n: usize, d: usize, lengthscale: &[f64]) -> Vec<f64> {
    let mut z = vec![0.0; n * d];
    for i in 0..n {
        for k in 0..d {
            z[k * n + i] = x[i * d + k] / lengthscale[k];
        }
    }
    z
}

/// Define `$name`, which runs `$body` compiled for AVX2 when the CPU has it and for the
/// baseline otherwise, and (in tests) `$baseline`, the baseline build alone. Both compile
/// the same source with the same operations per element in the same order (no fused
/// multiply-adds, sums in explicit lanes), so they give the same bits.
macro_rules! dispatched {
    ($(#[$doc:meta])* $vis:vis fn $name:ident, $baseline:ident ($($arg:ident: $ty:ty),* $(,)?)
        -> $ret:ty = $body:ident) => {
        $(#[$doc])*
        $vis fn $name($($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                unsafe fn avx2($($arg: $ty),*) -> $ret {
                    $body($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2 (checked on the line above).
                    return unsafe { avx2($($arg),*) };
                }
            }
            $body($($arg),*)
        }

        #[cfg(test)]
        fn $baseline($($arg: $ty),*) -> $ret {
            $body($($arg),*)
        }
    };
}

/// Lanes of the explicit partial sums: a fixed number, whatever the vector width, so that a
/// sum's value does not depend on the instruction set it was compiled for.
const LANES: usize = 8;

/// `sum_t a[t]`, in `LANES` partial sums added in a fixed order.
#[inline(always)]
fn lane_total(a: &[f64]) -> f64 {
    let mut acc = [0.0; LANES];
    let chunks = a.chunks_exact(LANES);
    let rest = chunks.remainder();
    for x in chunks {
        for l in 0..LANES {
            acc[l] += x[l];
        }
    }
    for l in 0..rest.len() {
        acc[l] += rest[l];
    }
    lane_sum(&acc)
}

/// `sum_t w[t] (z[t] - c)^2`, in `LANES` partial sums added in a fixed order.
#[inline(always)]
fn lane_weighted_sq(w: &[f64], z: &[f64], c: f64) -> f64 {
    let mut acc = [0.0; LANES];
    let (wc, zc) = (w.chunks_exact(LANES), z.chunks_exact(LANES));
    let (wr, zr) = (wc.remainder(), zc.remainder());
    for (x, y) in wc.zip(zc) {
        for l in 0..LANES {
            let t = y[l] - c;
            acc[l] += x[l] * t * t;
        }
    }
    for l in 0..wr.len() {
        let t = zr[l] - c;
        acc[l] += wr[l] * t * t;
    }
    lane_sum(&acc)
}

#[inline(always)]
fn lane_sum(acc: &[f64; LANES]) -> f64 {
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]))
}

/// Squared scaled distances from point `zj` to points `lo..hi` of `za` into `r2`.
#[inline(always)]
fn sq_dists(za: &[f64], na: usize, lo: usize, hi: usize, zj: &[f64], r2: &mut [f64]) {
    r2.fill(0.0);
    for (k, &zjk) in zj.iter().enumerate() {
        let col = &za[k * na + lo..k * na + hi];
        for (r, &zi) in r2.iter_mut().zip(col) {
            let t = zi - zjk;
            *r += t * t;
        }
    }
}

dispatched! {
    /// Fill columns `c0..c1` of the kernel matrix below and on the diagonal; `cols` holds
    /// those columns (n values each, rows above the diagonal untouched). The diagonal gets
    /// `diag` added (noise plus jitter).
    pub(crate) fn fill_lower_columns, fill_lower_columns_baseline(kernel: Kernel, z: &[f64],
        n: usize, d: usize, c0: usize, c1: usize, sf2: f64, diag: f64, cols: &mut [f64])
        -> () = fill_body
}

#[inline(always)]
fn fill_body(
    kernel: Kernel,
    z: &[f64],
    n: usize,
    d: usize,
    c0: usize,
    c1: usize,
    sf2: f64,
    diag: f64,
    cols: &mut [f64],
) {
    let mut zj = vec![0.0; d];
    for j in c0..c1 {
        let col = &mut cols[(j - c0) * n + j..(j - c0 + 1) * n];
        for (k, v) in zj.iter_mut().enumerate() {
            *v = z[k * n + j];
        }
        sq_dists(z, n, j, n, &zj, col);
        match kernel {
            Kernel::SquaredExp => col.iter_mut().for_each(|c| *c = kernel_se(*c, sf2)),
            Kernel::Matern52 => col.iter_mut().for_each(|c| *c = kernel_m52(*c, sf2)),
        }
        col[0] += diag;
    }
}

// One kernel per loop, so that the match is outside the vectorised loops.
#[inline(always)]
fn kernel_se(r2: f64, sf2: f64) -> f64 {
    Kernel::SquaredExp.eval(r2, sf2)
}

#[inline(always)]
fn kernel_m52(r2: f64, sf2: f64) -> f64 {
    Kernel::Matern52.eval(r2, sf2)
}

dispatched! {
    /// Columns `c0..c1`'s share of the likelihood gradient: with `kinv` holding those
    /// columns of `K^-1` (lower triangles, n values per column), adds
    /// `sum_{i>j} W_ij dK_ij/dtheta` to `acc` (lengthscales, then signal) and returns
    /// `sum_j W_jj`. `buf` needs `2 n` values.
    pub(crate) fn gradient_columns, gradient_columns_baseline(kernel: Kernel, z: &[f64],
        n: usize, d: usize, c0: usize, c1: usize, sf2: f64, alpha: &[f64], kinv: &[f64],
        acc: &mut [f64], buf: &mut [f64]) -> f64 = gradient_body
}

#[inline(always)]
fn gradient_body(
    kernel: Kernel,
    z: &[f64],
    n: usize,
    d: usize,
    c0: usize,
    c1: usize,
    sf2: f64,
    alpha: &[f64],
    kinv: &[f64],
    acc: &mut [f64],
    buf: &mut [f64],
) -> f64 {
    let mut zj = vec![0.0; d];
    let mut tr = 0.0;
    for j in c0..c1 {
        let kinv_col = &kinv[(j - c0) * n + j..(j - c0 + 1) * n];
        tr += alpha[j] * alpha[j] - kinv_col[0];
        let m = n - j - 1;
        if m == 0 {
            continue;
        }
        for (k, v) in zj.iter_mut().enumerate() {
            *v = z[k * n + j];
        }
        let (r2, wg) = buf[..2 * m].split_at_mut(m);
        sq_dists(z, n, j + 1, n, &zj, r2);
        let aj = alpha[j];
        let (alpha_i, kinv_i) = (&alpha[j + 1..], &kinv_col[1..]);
        // r2 becomes W_ij k_ij, wg becomes W_ij g_ij.
        match kernel {
            Kernel::SquaredExp => slope_pass(Kernel::SquaredExp, r2, wg, alpha_i, kinv_i, aj, sf2),
            Kernel::Matern52 => slope_pass(Kernel::Matern52, r2, wg, alpha_i, kinv_i, aj, sf2),
        }
        acc[d] += lane_total(r2);
        for (k, &zjk) in zj.iter().enumerate() {
            acc[k] += lane_weighted_sq(wg, &z[k * n + j + 1..k * n + n], zjk);
        }
    }
    tr
}

/// Turn squared distances `r2` into `W k` and fill `wg` with `W g`, where
/// `W_i = alpha_i a_j - K^-1_ij` (one column of `W = alpha alpha^T - K^-1`).
#[inline(always)]
fn slope_pass(
    kernel: Kernel,
    r2: &mut [f64],
    wg: &mut [f64],
    alpha_i: &[f64],
    kinv_i: &[f64],
    aj: f64,
    sf2: f64,
) {
    for (((r, g), &a), &ki) in r2.iter_mut().zip(wg.iter_mut()).zip(alpha_i).zip(kinv_i) {
        let w = a * aj - ki;
        let (k, s) = kernel.eval_with_slope(*r, sf2);
        *r = w * k;
        *g = w * s;
    }
}

dispatched! {
    /// Cross-covariance block: for each of the `m` test points (rows of `zs`,
    /// dimension-major with `m` points), the column of covariances with all `n` training
    /// points, written into `out[t * n..(t + 1) * n]` (an n x m column-major matrix).
    pub(crate) fn cross_columns, cross_columns_baseline(kernel: Kernel, z: &[f64], n: usize,
        d: usize, zs: &[f64], m: usize, sf2: f64, out: &mut [f64]) -> () = cross_body
}

#[inline(always)]
fn cross_body(
    kernel: Kernel,
    z: &[f64],
    n: usize,
    d: usize,
    zs: &[f64],
    m: usize,
    sf2: f64,
    out: &mut [f64],
) {
    let mut zj = vec![0.0; d];
    for t in 0..m {
        for (k, v) in zj.iter_mut().enumerate() {
            *v = zs[k * m + t];
        }
        let col = &mut out[t * n..(t + 1) * n];
        sq_dists(z, n, 0, n, &zj, col);
        match kernel {
            Kernel::SquaredExp => col.iter_mut().for_each(|c| *c = kernel_se(*c, sf2)),
            Kernel::Matern52 => col.iter_mut().for_each(|c| *c = kernel_m52(*c, sf2)),
        }
    }
}
#[cfg(test)]
mod tests {
    use super::*;

    /// Eq. 3.8 and Eq. 2.11 written out literally, with unscaled inputs.
    fn direct(kernel: Kernel, a: &[f64], b: &[f64], l: &[f64], sf2: f64) -> f64 {
        let mut q = 0.0;
        for k in 0..a.len() {
            // (x_a - x_b)^T Lambda^-1 (x_a - x_b), Lambda = diag(l^2)
            q += (a[k] - b[k]) * (a[k] - b[k]) / (l[k] * l[k]);
        }
        match kernel {
            Kernel::SquaredExp => sf2 * (-0.5 * q).exp(),
            Kernel::Matern52 => {
                let r = q.sqrt();
                sf2 * (1.0 + 5f64.sqrt() * r + 5.0 / 3.0 * r * r) * (-(5f64.sqrt()) * r).exp()
            }
        }
    }

    #[test]
    fn kernel_values_match_equations() {
        let a = [0.3, -1.2, 2.0];
        let b = [1.1, 0.4, 1.5];
        let l = [0.7, 2.5, 1.3];
        let sf2 = 1.7;
        for kernel in [Kernel::SquaredExp, Kernel::Matern52] {
            let want = direct(kernel, &a, &b, &l, sf2);
            let r2: f64 = (0..3).map(|k| ((a[k] - b[k]) / l[k]).powi(2)).sum();
            let got = kernel.eval(r2, sf2);
            assert!((got - want).abs() < 1e-14, "{kernel:?}: {got} vs {want}");
            assert_eq!(kernel.eval(0.0, sf2), sf2);
            // Through the matrix path: column 0 of a 2-point kernel matrix.
            let x = [a, b].concat();
            let z = scaled_dim_major(&x, 2, 3, &l);
            let mut col = [0.0; 2];
            fill_lower_columns(kernel, &z, 2, 3, 0, 1, sf2, 0.25, &mut col);
            assert!((col[0] - (sf2 + 0.25)).abs() < 1e-15);
            assert!((col[1] - want).abs() < 1e-14);
        }
        // Spot values: SE at r = 1 is e^-1/2; Matérn 5/2 at r = 1.
        assert!((Kernel::SquaredExp.eval(1.0, 1.0) - 0.606_530_659_712_633_4).abs() < 1e-15);
        let m = (1.0 + 5f64.sqrt() + 5.0 / 3.0) * (-(5f64.sqrt())).exp();
        assert!((Kernel::Matern52.eval(1.0, 1.0) - m).abs() < 1e-15);
        assert!((m - 0.523_994_108_831_820_3).abs() < 1e-12, "{m}");
        // Far apart: exactly uncorrelated, continuous up to 1e-30 at the cut.
        for kernel in [Kernel::SquaredExp, Kernel::Matern52] {
            assert_eq!(kernel.eval(1e6, 1.0), 0.0);
            assert_eq!(kernel.eval_with_slope(1e6, 1.0), (0.0, 0.0));
        }
        assert!(Kernel::SquaredExp.eval(SE_MAX_R2, 1.0) < 1.1e-30);
        assert_eq!(Kernel::SquaredExp.eval(SE_MAX_R2 + 1e-9, 1.0), 0.0);
        let r2 = MATERN_MAX_A * MATERN_MAX_A / 5.0;
        assert!(Kernel::Matern52.eval(r2, 1.0) < 1e-30);
        assert!(Kernel::Matern52.eval(r2, 1.0) > 1e-33);
    }

    #[test]
    fn exp_matches_libm_to_2_ulp() {
        // A dense grid over the kernels' range, the reduction's boundaries (half-integer
        // multiples of ln 2) and the clamps.
        let mut xs: Vec<f64> = (0..=200_000)
            .map(|i| -90.0 * i as f64 / 200_000.0)
            .collect();
        for k in 0..200 {
            let b = -(k as f64 + 0.5) * std::f64::consts::LN_2;
            xs.extend([b, b.next_up(), b.next_down()]);
        }
        xs.extend([0.0, -0.0, -1e-300, -5e-324, -699.9, -700.0]);
        let mut worst = 0.0f64;
        for &x in &xs {
            let (got, want) = (exp_nonpositive(x), x.exp());
            let ulps = (got - want).abs() / (want * f64::EPSILON);
            worst = worst.max(ulps);
            assert!(
                ulps <= 2.0,
                "exp({x:e}) = {got:e}, libm {want:e}: {ulps:.2} ulp"
            );
        }
        assert!(
            worst > 0.0,
            "a grid that never differs from libm tests nothing"
        );
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert_eq!(
            exp_nonpositive(-1e4),
            (-700f64).exp().max(exp_nonpositive(-700.0))
        );
        assert!(exp_nonpositive(f64::NEG_INFINITY) > 0.0);
        assert!(exp_nonpositive(f64::NAN).is_nan());
    }

    #[test]
    fn avx2_and_baseline_passes_give_the_same_bits() {
        // The dispatched pass (AVX2 where the CPU has it) against the same source compiled
        // for the baseline, on data with cut-off pairs and lengths not a multiple of LANES.
        let (n, d) = (37, 3);
        let mut rng = crate::rng::Rng::new(5);
        let z: Vec<f64> = (0..n * d).map(|_| 6.0 * rng.normal()).collect();
        let alpha: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        let kinv: Vec<f64> = (0..n * n).map(|_| rng.normal()).collect();
        for kernel in [Kernel::SquaredExp, Kernel::Matern52] {
            let mut a = vec![0.0; n * n];
            fill_lower_columns(kernel, &z, n, d, 0, n, 1.3, 0.1, &mut a);
            let mut b = vec![0.0; n * n];
            fill_lower_columns_baseline(kernel, &z, n, d, 0, n, 1.3, 0.1, &mut b);
            assert_eq!(a, b);
            assert!(a.contains(&0.0) && a.iter().any(|&v| v > 0.0));
            let (zs, m) = (&z[..5 * d], 5);
            let (mut ca, mut cb) = (vec![0.0; n * m], vec![0.0; n * m]);
            cross_columns(kernel, &z, n, d, zs, m, 0.7, &mut ca);
            cross_columns_baseline(kernel, &z, n, d, zs, m, 0.7, &mut cb);
            assert_eq!(ca, cb);
            let (mut ga, mut gb) = (vec![0.0; d + 1], vec![0.0; d + 1]);
            let mut buf = vec![0.0; 2 * n];
            let ta = gradient_columns(
                kernel, &z, n, d, 0, n, 1.3, &alpha, &kinv, &mut ga, &mut buf,
            );
            let tb = gradient_columns_baseline(
                kernel, &z, n, d, 0, n, 1.3, &alpha, &kinv, &mut gb, &mut buf,
            );
            assert_eq!((ta, ga), (tb, gb));
        }
    }

    #[test]
    fn slope_is_the_log_lengthscale_derivative() {
        // d k / d log l for a 1-D pair, by central differences in log l.
        for kernel in [Kernel::SquaredExp, Kernel::Matern52] {
            let (dx, l, sf2) = (0.8f64, 1.3f64, 2.0f64);
            let k_at = |ll: f64| kernel.eval((dx / ll.exp()).powi(2), sf2);
            let h = 1e-5;
            let fd = (k_at(l.ln() + h) - k_at(l.ln() - h)) / (2.0 * h);
            let (_, g) = kernel.eval_with_slope((dx / l).powi(2), sf2);
            let an = g * (dx / l).powi(2);
            assert!((fd - an).abs() < 1e-9, "{kernel:?}: {fd} vs {an}");
        }
    }

    #[test]
    fn serde_names() {
        assert_eq!(
            serde_json::to_string(&Kernel::SquaredExp).unwrap(),
            "\"se\""
        );
        assert_eq!(
            serde_json::from_str::<Kernel>("\"matern52\"").unwrap(),
            Kernel::Matern52
        );
        assert_eq!("se".parse::<Kernel>().unwrap(), Kernel::SquaredExp);
    }
}
