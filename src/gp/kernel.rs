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
    #[inline]
    pub fn eval(self, r2: f64, sf2: f64) -> f64 {
        match self {
            Kernel::SquaredExp if r2 <= SE_MAX_R2 => sf2 * (-0.5 * r2).exp(),
            Kernel::Matern52 => {
                let a = (5.0 * r2).sqrt();
                if a > MATERN_MAX_A {
                    return 0.0;
                }
                sf2 * (1.0 + a + a * a / 3.0) * (-a).exp()
            }
            _ => 0.0,
        }
    }

    /// The covariance and `g` with `dk/dlog l_d = g (z_ad - z_bd)^2` (module docs).
    #[inline]
    fn eval_with_slope(self, r2: f64, sf2: f64) -> (f64, f64) {
        match self {
            Kernel::SquaredExp if r2 <= SE_MAX_R2 => {
                let k = sf2 * (-0.5 * r2).exp();
                (k, k)
            }
            Kernel::Matern52 => {
                let a = (5.0 * r2).sqrt();
                if a > MATERN_MAX_A {
                    return (0.0, 0.0);
                }
                let e = sf2 * (-a).exp();
                (e * (1.0 + a + a * a / 3.0), e * (1.0 + a) * (5.0 / 3.0))
            }
            _ => (0.0, 0.0),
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

impl std::str::FromStr for Kernel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "se" | "rbf" => Ok(Kernel::SquaredExp),
            "matern52" => Ok(Kernel::Matern52),
            _ => Err(format!("unknown kernel {s:?} (expected se or matern52)")),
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

/// Squared scaled distances from point `j` of `zb` to points `lo..hi` of `za` into `r2`.
#[inline]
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

/// Fill column `j` (rows `j..n`, i.e. the lower triangle) of the kernel matrix, `col` being
/// that part of the column. The diagonal gets `diag` added (noise plus jitter).
pub(crate) fn fill_lower_column(
    kernel: Kernel,
    z: &[f64],
    n: usize,
    d: usize,
    j: usize,
    sf2: f64,
    diag: f64,
    col: &mut [f64],
) {
    let zj: Vec<f64> = (0..d).map(|k| z[k * n + j]).collect();
    sq_dists(z, n, j, n, &zj, col);
    for c in col.iter_mut() {
        *c = kernel.eval(*c, sf2);
    }
    col[0] += diag;
}

/// One column's share of the likelihood gradient: with `kinv_col` the lower part (rows
/// `j..n`) of column `j` of `K^-1`, adds `sum_{i>j} W_ij dK_ij/dtheta` to `acc` (lengthscales
/// then signal) and returns `W_jj`. `buf` needs `2 (n - j)` scratch values.
#[allow(clippy::too_many_arguments)]
pub(crate) fn gradient_column(
    kernel: Kernel,
    z: &[f64],
    n: usize,
    d: usize,
    j: usize,
    sf2: f64,
    alpha: &[f64],
    kinv_col: &[f64],
    acc: &mut [f64],
    buf: &mut [f64],
) -> f64 {
    let m = n - j - 1;
    let wjj = alpha[j] * alpha[j] - kinv_col[0];
    if m == 0 {
        return wjj;
    }
    let (r2, wg) = buf[..2 * m].split_at_mut(m);
    let zj: Vec<f64> = (0..d).map(|k| z[k * n + j]).collect();
    sq_dists(z, n, j + 1, n, &zj, r2);
    let aj = alpha[j];
    let mut sig = 0.0;
    for t in 0..m {
        let w = alpha[j + 1 + t] * aj - kinv_col[1 + t];
        let (k, g) = kernel.eval_with_slope(r2[t], sf2);
        sig += w * k;
        wg[t] = w * g;
    }
    acc[d] += sig;
    for (k, &zjk) in zj.iter().enumerate() {
        let col = &z[k * n + j + 1..k * n + n];
        let mut s = 0.0;
        for (&w, &zi) in wg.iter().zip(col) {
            let t = zi - zjk;
            s += w * t * t;
        }
        acc[k] += s;
    }
    wjj
}

/// Cross-covariance block: for each of the `m` test points (rows of `zs`, dimension-major
/// with `m` points), the column of covariances with all `n` training points, written into
/// `out[t * n..(t + 1) * n]` (an n x m column-major matrix).
pub(crate) fn cross_columns(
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
        for c in col.iter_mut() {
            *c = kernel.eval(*c, sf2);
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
            fill_lower_column(kernel, &z, 2, 3, 0, sf2, 0.25, &mut col);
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
