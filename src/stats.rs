//! Tests for comparing two models' prediction errors when the errors are autocorrelated,
//! and for testing several candidates at once: what the diagnosis decides with.
//!
//! - [`diebold_mariano`]: is model B's loss lower than model A's on the same rows? The loss
//!   differential `d_t = L_A(t) - L_B(t)` of anchored multi-step predictions is strongly
//!   autocorrelated, so its mean is divided by a heteroskedasticity-and-autocorrelation
//!   consistent (HAC) standard error: Newey-West (1987) with Bartlett weights and Andrews'
//!   (1991) AR(1) plug-in bandwidth, at least `horizon - 1` lags (Diebold and Mariano 1995),
//!   with the small-sample correction of Harvey, Leybourne and Newbold (1997).
//! - [`holm`]: Holm's (1979) step-down adjustment of several p-values, which keeps the
//!   family-wise error rate at alpha whatever the dependence between the tests.
//! - [`nrmse`]: the error measure of Eq. 3.15, the one every comparison reports.
//! - [`mean_std`]: the one standardisation (k-means inputs, GP dynamics inputs, GP targets).
//! - [`normal_sf`]: the upper tail of the standard normal, from a complementary error
//!   function accurate to about 1e-15 relative (W. J. Cody's rational approximations).

/// The root mean square of `errors`; NaN without any.
pub fn rms(errors: impl IntoIterator<Item = f64>) -> f64 {
    let (s, k) = errors
        .into_iter()
        .fold((0.0, 0usize), |(s, k), e| (s + e * e, k + 1));
    if k == 0 {
        f64::NAN
    } else {
        (s / k as f64).sqrt()
    }
}

/// The NRMSE of Eq. 3.15 in its standard form: the RMS of the prediction errors over the
/// range (max - min) of the true values they are errors of, or over 1 where that range is
/// not above 0 (a constant truth); NaN without errors. Every NRMSE of pam is this one; the
/// callers choose the errors (a rollout's valid rows, the finite ones, a free run's all).
pub fn nrmse(errors: impl IntoIterator<Item = f64>, range: f64) -> f64 {
    rms(errors) / if range > 0.0 { range } else { 1.0 }
}

/// The one standardisation of pam, `z = (v - mean) / std`: the mean of `values` and their
/// population standard deviation (two-pass: no cancellation for values with a large
/// offset). Values that are all equal get their value as the mean and 1 as the standard
/// deviation, so that their `z` is exactly 0 (a rounded sum would leave them a tiny spread
/// that blows rounding up to values of order 1); none get mean 0 and std 1. k-means
/// clusters standardised columns, a GP dynamics model standardises its inputs, and a GP its
/// targets (scikit-learn's `normalize_y`).
pub fn mean_std(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let mut all = values.clone();
    let Some(first) = all.next() else {
        return (0.0, 1.0);
    };
    if all.all(|v| v == first) {
        return (first, 1.0);
    }
    let (sum, n) = values
        .clone()
        .fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    let mean = sum / n as f64;
    let var = values.map(|v| (v - mean) * (v - mean)).sum::<f64>() / n as f64;
    let std = var.sqrt();
    (mean, if std > 0.0 { std } else { 1.0 })
}

/// [`mean_std`] of each column of the row-major matrix `x` with `n_cols` columns.
pub fn column_mean_std(x: &[f64], n_cols: usize) -> (Vec<f64>, Vec<f64>) {
    (0..n_cols)
        .map(|c| mean_std(x.iter().skip(c).step_by(n_cols).copied()))
        .unzip()
}

/// Standardises the rows of the row-major matrix `x` in place with the given column means
/// and standard deviations (of [`column_mean_std`], here or stored with a model).
pub fn standardize_rows(x: &mut [f64], mean: &[f64], std: &[f64]) {
    let d = mean.len();
    for row in x.chunks_exact_mut(d) {
        for k in 0..d {
            row[k] = (row[k] - mean[k]) / std[k];
        }
    }
}

/// The outcome of a one-sided Diebold-Mariano test of `E[d] > 0`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DmTest {
    /// Rows compared.
    pub n: usize,
    /// Mean loss differential (positive: the second model predicts better).
    pub mean: f64,
    /// HAC standard error of the mean.
    pub se: f64,
    /// Lags in the HAC variance.
    pub lags: usize,
    /// Test statistic with the small-sample correction.
    pub stat: f64,
    /// One-sided p-value of `E[d] <= 0` (normal reference).
    pub p: f64,
}

/// Diebold-Mariano test that the loss differential `d` has a positive mean: `d[t] =
/// loss_a[t] - loss_b[t]` on the same rows, for predictions `horizon` steps ahead (1 for
/// one-step). Non-finite entries are dropped. Fewer than 10 rows, or a differential that
/// is constant, give p = 1 unless the mean is positive and the spread zero (then p = 0).
pub fn diebold_mariano(d: &[f64], horizon: usize) -> DmTest {
    let d: Vec<f64> = d.iter().copied().filter(|x| x.is_finite()).collect();
    let n = d.len();
    let mean = if n > 0 {
        d.iter().sum::<f64>() / n as f64
    } else {
        0.0
    };
    let fail = |p: f64| DmTest {
        n,
        mean,
        se: 0.0,
        lags: 0,
        stat: if p == 0.0 { f64::INFINITY } else { 0.0 },
        p,
    };
    if n < 10 {
        return fail(1.0);
    }
    let c: Vec<f64> = d.iter().map(|x| x - mean).collect();
    let gamma = |k: usize| -> f64 { (k..n).map(|t| c[t] * c[t - k]).sum::<f64>() / n as f64 };
    let g0 = gamma(0);
    if g0 <= 0.0 {
        return fail(if mean > 0.0 { 0.0 } else { 1.0 });
    }
    let lags = bandwidth(&c, g0).max(horizon.saturating_sub(1)).min(n - 1);
    let mut lrv = g0;
    for k in 1..=lags {
        lrv += 2.0 * (1.0 - k as f64 / (lags + 1) as f64) * gamma(k);
    }
    // Bartlett weights keep the estimate non-negative; guard the rounding all the same.
    let lrv = lrv.max(1e-12 * g0);
    let se = (lrv / n as f64).sqrt();
    let h = horizon.max(1) as f64;
    let nf = n as f64;
    let hln = ((nf + 1.0 - 2.0 * h + h * (h - 1.0) / nf) / nf)
        .max(0.0)
        .sqrt();
    let stat = mean / se * hln;
    DmTest {
        n,
        mean,
        se,
        lags,
        stat,
        p: normal_sf(stat),
    }
}

/// Andrews' (1991) plug-in bandwidth for the Bartlett kernel from an AR(1) fit of the
/// centred series: `1.1447 (alpha n)^(1/3)`, `alpha = 4 rho^2 / ((1 - rho)^2 (1 + rho)^2)`.
fn bandwidth(c: &[f64], g0: f64) -> usize {
    let n = c.len();
    let g1: f64 = (1..n).map(|t| c[t] * c[t - 1]).sum::<f64>() / n as f64;
    let rho = (g1 / g0).clamp(-0.97, 0.97);
    let alpha = 4.0 * rho * rho / ((1.0 - rho).powi(2) * (1.0 + rho).powi(2));
    (1.1447 * (alpha * n as f64).cbrt()).floor() as usize
}

/// Holm's step-down adjusted p-values, in the order given: with the p-values sorted
/// ascending, `p_(i)` becomes `max_{j <= i} min(1, (m - j + 1) p_(j))`. Rejecting where the
/// adjusted value is at most alpha controls the family-wise error rate at alpha.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut out = vec![1.0; m];
    let mut running = 0.0f64;
    for (rank, &i) in order.iter().enumerate() {
        let adj = ((m - rank) as f64 * p[i]).min(1.0);
        running = running.max(adj);
        out[i] = if p[i].is_nan() { 1.0 } else { running };
    }
    out
}

/// `P(Z > x)` for a standard normal `Z`.
pub fn normal_sf(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    0.5 * erfc(x / std::f64::consts::SQRT_2)
}

/// The complementary error function (Cody 1969, rational Chebyshev approximations in three
/// ranges; relative error below about 1e-15). The coefficients are Cody's as published.
#[allow(clippy::excessive_precision)]
pub fn erfc(x: f64) -> f64 {
    if x.is_nan() {
        return f64::NAN;
    }
    let ax = x.abs();
    let r = if ax < 0.5 {
        // erf by a rational function of x^2.
        const A: [f64; 5] = [
            3.161_123_743_870_565_6e0,
            1.138_641_541_510_501_6e2,
            3.774_852_376_853_020_2e2,
            3.209_377_589_138_469_5e3,
            1.857_777_061_846_031_5e-1,
        ];
        const B: [f64; 4] = [
            2.360_129_095_234_412_1e1,
            2.440_246_379_344_441_7e2,
            1.282_616_526_077_372_3e3,
            2.844_236_833_439_170_6e3,
        ];
        let z = x * x;
        let mut num = A[4] * z;
        let mut den = z;
        for i in 0..3 {
            num = (num + A[i]) * z;
            den = (den + B[i]) * z;
        }
        let erf = x * (num + A[3]) / (den + B[3]);
        return 1.0 - erf;
    } else if ax < 4.0 {
        const C: [f64; 9] = [
            5.641_884_969_886_700_9e-1,
            8.883_149_794_388_375_9e0,
            6.611_919_063_714_163e1,
            2.986_351_381_974_001_3e2,
            8.819_522_212_417_690_9e2,
            1.712_047_612_634_070_7e3,
            2.051_078_377_826_071_6e3,
            1.230_339_354_797_997_2e3,
            2.153_115_354_744_038_5e-8,
        ];
        const D: [f64; 8] = [
            1.574_492_611_070_983_5e1,
            1.176_939_508_913_125e2,
            5.371_811_018_620_098_6e2,
            1.621_389_574_566_690_2e3,
            3.290_799_235_733_459_7e3,
            4.362_619_090_143_247e3,
            3.439_367_674_143_721_6e3,
            1.230_339_354_803_749_4e3,
        ];
        let mut num = C[8] * ax;
        let mut den = ax;
        for i in 0..7 {
            num = (num + C[i]) * ax;
            den = (den + D[i]) * ax;
        }
        let r = (num + C[7]) / (den + D[7]);
        tail(ax, r)
    } else {
        const P: [f64; 6] = [
            3.053_266_349_612_323_4e-1,
            3.603_448_999_498_044_4e-1,
            1.257_817_261_112_292_6e-1,
            1.608_378_514_874_227_6e-2,
            6.587_491_615_298_378_5e-4,
            1.631_538_713_730_709_6e-2,
        ];
        const Q: [f64; 5] = [
            2.568_520_192_289_822,
            1.872_952_849_923_460_4e0,
            5.279_051_029_514_284_1e-1,
            6.051_834_131_244_131_9e-2,
            2.335_204_976_268_691_8e-3,
        ];
        let z = 1.0 / (ax * ax);
        let mut num = P[5] * z;
        let mut den = z;
        for i in 0..4 {
            num = (num + P[i]) * z;
            den = (den + Q[i]) * z;
        }
        let r = z * (num + P[4]) / (den + Q[4]);
        let r = (1.0 / std::f64::consts::PI.sqrt() - r) / ax;
        tail(ax, r)
    };
    if x < 0.0 {
        2.0 - r
    } else {
        r
    }
}

/// `exp(-x^2) r`, with `x^2` split so that its rounding does not cost accuracy (Cody).
fn tail(ax: f64, r: f64) -> f64 {
    let y = (ax * 16.0).trunc() / 16.0;
    let del = (ax - y) * (ax + y);
    (-y * y).exp() * (-del).exp() * r
}

/// The random-effects mean of estimates `x` with standard errors `se` (DerSimonian and
/// Laird 1986): the between-estimate variance `tau^2 = max(0, (Q - (k - 1)) / (S1 - S2 /
/// S1))` from Cochran's `Q = sum w (x - x_w)^2` with `w = 1 / se^2`, `S1 = sum w`, `S2 =
/// sum w^2`, then the mean weighted by `1 / (se^2 + tau^2)`. Returns the mean, its standard
/// error `(sum 1 / (se^2 + tau^2))^-1/2` and `tau^2`. An estimate with a large error of its
/// own counts less; estimates that scatter more than their errors say are weighted nearly
/// alike. `None` for no estimates or a non-positive or non-finite error.
pub fn random_effects_mean(x: &[f64], se: &[f64]) -> Option<(f64, f64, f64)> {
    if x.is_empty() || x.len() != se.len() || se.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return None;
    }
    let w: Vec<f64> = se.iter().map(|s| 1.0 / (s * s)).collect();
    let s1: f64 = w.iter().sum();
    let s2: f64 = w.iter().map(|w| w * w).sum();
    let xw = x.iter().zip(&w).map(|(x, w)| w * x).sum::<f64>() / s1;
    let q: f64 = x.iter().zip(&w).map(|(x, w)| w * (x - xw).powi(2)).sum();
    let k = x.len() as f64;
    let tau2 = if x.len() > 1 {
        ((q - (k - 1.0)) / (s1 - s2 / s1)).max(0.0)
    } else {
        0.0
    };
    let ws: Vec<f64> = se.iter().map(|s| 1.0 / (s * s + tau2)).collect();
    let sw: f64 = ws.iter().sum();
    let mean = x.iter().zip(&ws).map(|(x, w)| w * x).sum::<f64>() / sw;
    Some((mean, (1.0 / sw).sqrt(), tau2))
}

/// The Wilson score interval of a proportion (Wilson 1927): `k` successes in `n` trials at
/// the normal quantile `z` (1.96 for 95 %), `(p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) /
/// (1 + z^2/n)` with `p = k / n`. Unlike `p +- z sqrt(p(1-p)/n)` it stays inside [0, 1] and
/// is not empty at 0 or n successes. `(0, 1)` for no trials.
pub fn wilson_interval(k: usize, n: usize, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = z * z;
    let centre = p + z2 / (2.0 * n);
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    let d = 1.0 + z2 / n;
    (
        ((centre - half) / d).max(0.0),
        ((centre + half) / d).min(1.0),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// The standardisation against closed forms: 1..=4 has mean 2.5 and population variance
    /// 1.25; an offset of 1e9 changes the mean only (two-pass: no cancellation); a constant
    /// 0.1 (whose rounded mean is not 0.1) is exactly 0 after it; none is (0, 1).
    #[test]
    fn mean_std_is_the_population_moments_and_constants_stay_zero() {
        assert_eq!(
            mean_std([1.0, 2.0, 3.0, 4.0].into_iter()),
            (2.5, 1.25f64.sqrt())
        );
        let (m, s) = mean_std([1.0, 2.0, 3.0, 4.0].iter().map(|v| v + 1e9));
        assert_eq!((m, s), (1e9 + 2.5, 1.25f64.sqrt()));
        let tenth = [0.1; 10];
        assert_ne!(
            tenth.iter().sum::<f64>() / 10.0,
            0.1,
            "the naive mean rounds"
        );
        assert_eq!(mean_std(tenth.iter().copied()), (0.1, 1.0));
        assert_eq!(mean_std(std::iter::empty()), (0.0, 1.0));
        // Columns of a row-major matrix, standardised with their own moments.
        let mut x = vec![1.0, 0.1, 2.0, 0.1, 3.0, 0.1, 4.0, 0.1];
        let (mean, std) = column_mean_std(&x, 2);
        assert_eq!((mean[1], std[1]), (0.1, 1.0));
        standardize_rows(&mut x, &mean, &std);
        let z0 = [-1.5, -0.5, 0.5, 1.5].map(|v| v / 1.25f64.sqrt());
        for (r, z) in z0.iter().enumerate() {
            assert!((x[2 * r] - z).abs() < 1e-15, "{x:?}");
            assert_eq!(x[2 * r + 1], 0.0);
        }
    }

    /// Eq. 3.15 by hand: errors 3 and -4 have an RMS of sqrt(12.5); over a range of 10, and
    /// over 1 for a constant truth; no errors give NaN, a non-finite one propagates.
    #[test]
    fn nrmse_is_the_rms_over_the_range() {
        assert_eq!(rms([3.0, -4.0]), 12.5f64.sqrt());
        assert_eq!(nrmse([3.0, -4.0], 10.0), 12.5f64.sqrt() / 10.0);
        assert_eq!(nrmse([3.0, -4.0], 0.0), 12.5f64.sqrt());
        assert!(nrmse([], 1.0).is_nan());
        assert!(nrmse([1.0, f64::NAN], 1.0).is_nan());
    }

    #[test]
    fn erfc_matches_known_values_in_every_range() {
        // Values from the closed forms erfc(0) = 1 and published tables (Abramowitz &
        // Stegun 7.1; high-precision values).
        let cases = [
            (0.0, 1.0),
            (0.1, 0.887_537_083_981_715_2),
            (0.3, 0.671_373_240_540_872_8),
            (0.5, 0.479_500_122_186_953_5),
            (1.0, 0.157_299_207_050_285_1),
            (2.0, 4.677_734_981_047_266e-3),
            (3.5, 7.430_983_723_414_128e-7),
            (4.5, 1.966_160_441_542_887_4e-10),
            (6.0, 2.151_973_671_249_891_3e-17),
            (-1.0, 1.842_700_792_949_715),
        ];
        for (x, want) in cases {
            let got = erfc(x);
            assert!(
                (got - want).abs() <= 1e-14 * want,
                "erfc({x}) = {got}, want {want}"
            );
        }
        assert!((normal_sf(1.959_963_984_540_054) - 0.025).abs() < 1e-15);
        assert!((normal_sf(-1.0) - 0.841_344_746_068_542_9).abs() < 1e-15);
        assert!(erfc(f64::NAN).is_nan());
        assert_eq!(erfc(40.0), 0.0);
    }

    #[test]
    fn holm_matches_a_hand_computed_case() {
        // Sorted 0.01, 0.02, 0.03, 0.5 times 4, 3, 2, 1: 0.04, 0.06, 0.06 (running max), 0.5.
        let adj = holm(&[0.03, 0.5, 0.01, 0.02]);
        let want = [0.06, 0.5, 0.04, 0.06];
        for (a, w) in adj.iter().zip(want) {
            assert!((a - w).abs() < 1e-15, "{adj:?}");
        }
        assert_eq!(holm(&[0.6, 0.7]), vec![1.0, 1.0]);
        assert!(holm(&[]).is_empty());
    }

    /// An AR(1) series `x_t = phi x_{t-1} + e_t` plus `mean`.
    fn ar1(rng: &mut Rng, n: usize, phi: f64, mean: f64) -> Vec<f64> {
        let mut x = 0.0;
        (0..n)
            .map(|_| {
                x = phi * x + rng.normal();
                x + mean
            })
            .collect()
    }

    #[test]
    fn under_the_null_p_is_uniform_and_with_an_effect_it_rejects() {
        let mut rng = Rng::new(3);
        for phi in [0.0, 0.5, 0.8] {
            let reps = 800;
            let mut below = 0;
            for _ in 0..reps {
                let d = ar1(&mut rng, 2000, phi, 0.0);
                if diebold_mariano(&d, 1).p < 0.05 {
                    below += 1;
                }
            }
            let rate = below as f64 / reps as f64;
            // 0.05 +- 3 binomial standard errors (0.023), plus the HAC estimator's known
            // small excess at strong autocorrelation.
            assert!((0.02..=0.095).contains(&rate), "phi {phi}: size {rate}");
        }
        // A mean of a tenth of the innovation's scale on 2000 autocorrelated rows.
        let mut hits = 0;
        for _ in 0..200 {
            let d = ar1(&mut rng, 2000, 0.5, 0.2);
            if diebold_mariano(&d, 1).p < 0.05 {
                hits += 1;
            }
        }
        assert!(hits >= 180, "power {hits}/200");
    }

    #[test]
    fn the_hac_variance_is_the_long_run_variance() {
        // For AR(1) the long-run variance of the mean is sigma^2 / (1 - phi)^2 / n: the
        // HAC standard error must be near it (the plain one is 1/sqrt(3) of it at 0.5).
        let mut rng = Rng::new(9);
        let (n, phi) = (20_000, 0.5);
        let d = ar1(&mut rng, n, phi, 0.0);
        let t = diebold_mariano(&d, 1);
        let want = (1.0 / (1.0 - phi) / (n as f64).sqrt()).abs();
        assert!((t.se / want - 1.0).abs() < 0.12, "se {} want {want}", t.se);
        assert!(t.lags >= 5, "lags {}", t.lags);
        // A horizon forces at least h - 1 lags; short or constant input is no evidence.
        assert!(diebold_mariano(&d[..500], 40).lags >= 39);
        assert_eq!(diebold_mariano(&[1.0; 5], 1).p, 1.0);
        assert_eq!(diebold_mariano(&[0.0; 50], 1).p, 1.0);
        assert_eq!(diebold_mariano(&[0.5; 50], 1).p, 0.0);
    }

    /// By hand: estimates 1, 3, 6 with errors 1, 1, 2 (w = 1, 1, 0.25: the fixed-effect mean
    /// 5.5 / 2.25, Q, tau^2 and the reweighted mean step by step); equal errors and no
    /// scatter beyond them give the plain mean and tau^2 = 0.
    #[test]
    fn the_random_effects_mean_by_hand() {
        let (x, se) = ([1.0, 3.0, 6.0], [1.0, 1.0, 2.0]);
        let xw: f64 = (1.0 + 3.0 + 0.25 * 6.0) / 2.25;
        let q = (1.0 - xw).powi(2) + (3.0 - xw).powi(2) + 0.25 * (6.0 - xw).powi(2);
        let tau2 = ((q - 2.0) / (2.25 - 2.0625 / 2.25)).max(0.0);
        let w = [1.0 / (1.0 + tau2), 1.0 / (1.0 + tau2), 1.0 / (4.0 + tau2)];
        let sw: f64 = w.iter().sum();
        let mean = (w[0] * 1.0 + w[1] * 3.0 + w[2] * 6.0) / sw;
        let (m, e, t) = random_effects_mean(&x, &se).unwrap();
        assert!(tau2 > 0.0);
        assert!(
            (m - mean).abs() < 1e-14
                && (e - sw.powf(-0.5)).abs() < 1e-14
                && (t - tau2).abs() < 1e-14
        );
        let (m, e, t) = random_effects_mean(&[1.0, 1.1, 0.9], &[1.0; 3]).unwrap();
        assert!((m - 1.0).abs() < 1e-14 && t == 0.0 && (e - 3f64.powf(-0.5)).abs() < 1e-14);
        assert!(random_effects_mean(&[1.0], &[0.0]).is_none());
    }
    /// Wilson's interval against the formula written out and values computed apart: 75 of
    /// 107 at z = 1.96 is 0.6084..0.7795; 0 of 10 is 0..0.2775 (not empty), 10 of 10 is
    /// 0.7225..1; the bounds of k and n - k mirror.
    #[test]
    fn wilson_interval_by_hand() {
        let (lo, hi) = wilson_interval(75, 107, 1.96);
        let (p, n, z2) = (75.0 / 107.0, 107.0, 1.96f64 * 1.96);
        let c = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
        let h = 1.96 * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / (1.0 + z2 / n);
        assert!((lo - (c - h)).abs() < 1e-15 && (hi - (c + h)).abs() < 1e-15);
        assert!(
            (lo - 0.6084).abs() < 1e-4 && (hi - 0.7795).abs() < 1e-4,
            "{lo} {hi}"
        );
        let (lo0, hi0) = wilson_interval(0, 10, 1.96);
        assert_eq!(lo0, 0.0);
        assert!((hi0 - 0.2775).abs() < 1e-4, "{hi0}");
        let (lo1, hi1) = wilson_interval(10, 10, 1.96);
        assert!((lo1 - (1.0 - hi0)).abs() < 1e-12 && hi1 == 1.0);
        assert_eq!(wilson_interval(0, 0, 1.96), (0.0, 1.0));
    }
}
