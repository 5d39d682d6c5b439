//! Tests of the GP against independent computations: finite differences, hand-computed
//! posteriors, scikit-learn's numbers, and statistical calibration on a known function.

use super::*;

fn random_data(n: usize, d: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = Rng::new(seed);
    let x: Vec<f64> = (0..n * d).map(|_| 4.0 * rng.uniform() - 2.0).collect();
    let y: Vec<f64> = (0..n)
        .map(|i| {
            let r = &x[i * d..(i + 1) * d];
            r.iter()
                .enumerate()
                .map(|(k, v)| ((k + 1) as f64 * v).sin())
                .sum::<f64>()
                + 0.1 * rng.normal()
        })
        .collect();
    (x, y)
}

/// Central differences of the LML in each log hyperparameter.
fn fd_gradient(x: &[f64], n: usize, d: usize, y: &[f64], kernel: Kernel, h: &Hyper) -> Vec<f64> {
    let theta = h.to_vec();
    let step = 1e-5;
    (0..theta.len())
        .map(|k| {
            let mut p = theta.clone();
            p[k] += step;
            let fp = log_marginal_likelihood(x, n, d, y, kernel, &Hyper::from_slice(&p))
                .unwrap()
                .0;
            p[k] -= 2.0 * step;
            let fm = log_marginal_likelihood(x, n, d, y, kernel, &Hyper::from_slice(&p))
                .unwrap()
                .0;
            (fp - fm) / (2.0 * step)
        })
        .collect()
}

#[test]
fn lml_gradient_matches_finite_differences() {
    let (n, d) = (20, 3);
    let mut rng = Rng::new(11);
    for trial in 0..4 {
        let (x, y) = random_data(n, d, 100 + trial);
        let (yn, _, _) = standardise(&y);
        for kernel in [Kernel::SquaredExp, Kernel::Matern52] {
            let h = Hyper {
                log_lengthscale: (0..d).map(|_| (0.3 + 2.7 * rng.uniform()).ln()).collect(),
                log_signal_var: (0.5 + 1.5 * rng.uniform()).ln(),
                log_noise_var: (0.01 + 0.3 * rng.uniform()).ln(),
            };
            let (_, g) = log_marginal_likelihood(&x, n, d, &yn, kernel, &h).unwrap();
            let fd = fd_gradient(&x, n, d, &yn, kernel, &h);
            let scale = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for k in 0..d + 2 {
                let err = (g[k] - fd[k]).abs();
                assert!(
                    err <= 1e-5 * g[k].abs().max(1e-2 * scale),
                    "{kernel:?} trial {trial} component {k}: analytic {} fd {}",
                    g[k],
                    fd[k]
                );
            }
        }
    }
}

#[test]
fn lml_gradient_on_the_blocked_parallel_path() {
    // n above the threshold for threads and faer's blocked factorisation: the column-block
    // reductions and the in-place factor/inverse must give the same derivatives.
    let (n, d) = (300, 2);
    let (x, y) = random_data(n, d, 5);
    let (yn, _, _) = standardise(&y);
    for kernel in [Kernel::SquaredExp, Kernel::Matern52] {
        let h = Hyper {
            log_lengthscale: vec![0.6f64.ln(), 1.4f64.ln()],
            log_signal_var: 0.8f64.ln(),
            log_noise_var: 0.05f64.ln(),
        };
        let (l1, g) = log_marginal_likelihood(&x, n, d, &yn, kernel, &h).unwrap();
        let (l2, g2) = log_marginal_likelihood(&x, n, d, &yn, kernel, &h).unwrap();
        assert_eq!((l1, &g), (l2, &g2), "not deterministic");
        let fd = fd_gradient(&x, n, d, &yn, kernel, &h);
        for k in 0..d + 2 {
            assert!(
                (g[k] - fd[k]).abs() <= 1e-5 * g[k].abs().max(1.0),
                "{kernel:?} {k}: {} vs {}",
                g[k],
                fd[k]
            );
        }
    }
}

#[test]
fn lml_value_matches_a_direct_computation() {
    // n = 2 by hand: K = [[a, b], [b, a]], log|K| = log(a^2 - b^2),
    // y^T K^-1 y = (a (y0^2 + y1^2) - 2 b y0 y1) / (a^2 - b^2).
    let x = [0.0, 1.0];
    let y = [0.7, -0.2];
    let h = Hyper {
        log_lengthscale: vec![0.7f64.ln()],
        log_signal_var: 1.5f64.ln(),
        log_noise_var: 0.1f64.ln(),
    };
    let a = 1.6;
    let b = 1.5 * (-1.0 / (2.0 * 0.49f64)).exp();
    let det = a * a - b * b;
    let quad = (a * (0.49 + 0.04) - 2.0 * b * 0.7 * -0.2) / det;
    let want = -0.5 * quad - 0.5 * det.ln() - (2.0 * std::f64::consts::PI).ln();
    let (got, _) = log_marginal_likelihood(&x, 2, 1, &y, Kernel::SquaredExp, &h).unwrap();
    assert!((got - want).abs() < 1e-13, "{got} vs {want}");
}

#[test]
fn prediction_matches_the_closed_form_on_two_points() {
    // y = [3, -1]: mean 1, population std 2, standardised [1, -1].
    let x = [0.0, 1.0];
    let y = [3.0, -1.0];
    let (l, sf2, sn2) = (0.7f64, 1.5f64, 0.1f64);
    for kernel in [Kernel::SquaredExp, Kernel::Matern52] {
        let h = Hyper {
            log_lengthscale: vec![l.ln()],
            log_signal_var: sf2.ln(),
            log_noise_var: sn2.ln(),
        };
        let gp = Gp::with_hyper(&x, 2, 1, &y, kernel, &h).unwrap();
        assert_eq!((gp.y_mean, gp.y_std), (1.0, 2.0));
        let k = |r: f64| match kernel {
            Kernel::SquaredExp => sf2 * (-0.5 * r * r).exp(),
            Kernel::Matern52 => {
                let a = 5f64.sqrt() * r;
                sf2 * (1.0 + a + a * a / 3.0) * (-a).exp()
            }
        };
        let a = sf2 + sn2;
        let b = k(1.0 / l);
        let det = a * a - b * b;
        // (K + sn2 I)^-1 = [[a, -b], [-b, a]] / det
        let xs = [0.3, -0.5, 1.0, 2.5];
        let (mean, var) = gp.predict(&xs, 4);
        for (t, &xt) in xs.iter().enumerate() {
            let k0 = k((xt - 0.0f64).abs() / l);
            let k1 = k((xt - 1.0f64).abs() / l);
            let w0 = (a * k0 - b * k1) / det;
            let w1 = (-b * k0 + a * k1) / det;
            let m = 1.0 + 2.0 * (w0 * 1.0 + w1 * -1.0);
            let v = 4.0 * (sf2 - (k0 * w0 + k1 * w1));
            assert!(
                (mean[t] - m).abs() < 1e-12,
                "{kernel:?} mean at {xt}: {} vs {m}",
                mean[t]
            );
            assert!(
                (var[t] - v).abs() < 1e-12,
                "{kernel:?} var at {xt}: {} vs {v}",
                var[t]
            );
        }
        assert_eq!(gp.predict_mean(&xs, 4), mean);
        assert!((gp.noise_var() - 4.0 * sn2).abs() < 1e-15);
        assert!((gp.signal_var() - 4.0 * sf2).abs() < 1e-14);
    }
}

#[test]
fn tiny_noise_interpolates_and_training_variance_is_noise_limited() {
    let n = 8;
    let x: Vec<f64> = (0..n).map(|i| i as f64 * 0.5).collect();
    let y: Vec<f64> = x.iter().map(|v| (1.3 * v).sin() + 0.2 * v).collect();
    for kernel in [Kernel::SquaredExp, Kernel::Matern52] {
        // Tiny noise: the mean interpolates the data and the variance vanishes there.
        let h = Hyper {
            log_lengthscale: vec![0.8f64.ln()],
            log_signal_var: 0.0,
            log_noise_var: 1e-10f64.ln(),
        };
        let gp = Gp::with_hyper(&x, n, 1, &y, kernel, &h).unwrap();
        let (m, v) = gp.predict(&x, n);
        for i in 0..n {
            assert!(
                (m[i] - y[i]).abs() < 1e-6,
                "{kernel:?} {i}: {} vs {}",
                m[i],
                y[i]
            );
            assert!(v[i] < 1e-8, "{kernel:?} {i}: var {}", v[i]);
        }
        // Real noise: at a training point the latent variance is below the noise variance
        // (the point alone would give sf2 sn2 / (sf2 + sn2)), and far away it returns to the
        // prior signal variance.
        let h = Hyper {
            log_noise_var: 0.2f64.ln(),
            ..h
        };
        let gp = Gp::with_hyper(&x, n, 1, &y, kernel, &h).unwrap();
        let (_, v) = gp.predict(&x, n);
        for (i, vi) in v.iter().enumerate() {
            assert!(*vi > 0.0 && *vi < gp.noise_var(), "{kernel:?} {i}: {vi}");
        }
        let (mfar, vfar) = gp.predict(&[100.0], 1);
        assert!((vfar[0] - gp.signal_var()).abs() < 1e-12);
        assert!((mfar[0] - gp.y_mean).abs() < 1e-12);
    }
}

/// `sin` on [0, 2 pi]^2 from 80 noisy points.
fn sine_problem(n: usize, seed: u64, noise: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut rng = Rng::new(seed);
    let tau = 2.0 * std::f64::consts::PI;
    let x: Vec<f64> = (0..2 * n).map(|_| tau * rng.uniform()).collect();
    let f: Vec<f64> = (0..n)
        .map(|i| x[2 * i].sin() + 0.5 * (x[2 * i + 1]).sin())
        .collect();
    let y = f.iter().map(|v| v + noise * rng.normal()).collect();
    (x, f, y)
}

#[test]
fn recovers_a_known_function_with_calibrated_variance() {
    let noise = 0.1;
    let (x, _, y) = sine_problem(80, 1, noise);
    let (xt, ft, yt) = sine_problem(2000, 2, noise);
    // scikit-learn on the same data (same kernels, 2 restarts) reaches latent RMSE 0.0671
    // (SE) and 0.0842 (Matérn 5/2, rougher prior for a smooth function), coverage 0.9635.
    for (kernel, max_rmse) in [(Kernel::SquaredExp, 0.075), (Kernel::Matern52, 0.095)] {
        let opts = FitOptions {
            kernel,
            restarts: 2,
            ..FitOptions::default()
        };
        let gp = Gp::fit(&x, 80, 2, &y, &opts).unwrap();
        let (m, v) = gp.predict(&xt, 2000);
        let rmse = (m.iter().zip(&ft).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / 2000.0).sqrt();
        let inside = (0..2000)
            .filter(|&i| (yt[i] - m[i]).abs() <= 2.0 * (v[i] + gp.noise_var()).sqrt())
            .count() as f64
            / 2000.0;
        let sn = gp.noise_var().sqrt();
        // 80 points at noise 0.1 pin the latent function down to below the noise.
        assert!(rmse < max_rmse, "{kernel:?}: latent RMSE {rmse}");
        assert!(
            (0.88..=0.99).contains(&inside),
            "{kernel:?}: 2-sigma coverage {inside}"
        );
        assert!((0.07..0.14).contains(&sn), "{kernel:?}: noise std {sn}");
    }
}

/// The restarts begin where the likelihood is informative and none strands. Drawn over
/// sklearn's whole box, a start with lengthscales near 1e-5 or 1e5 sees a flat likelihood
/// and stops at once at the noise-only model, whose LML for standardised targets is
/// `-n/2 (1 + ln 2 pi)` (noise variance 1). Here every restart lies in `restart_box`
/// (lengthscales within a tenth and ten times the inputs' spread of 1.15) and ends above
/// it by more than a tenth of it (here at -25.1 or -59.2 against -85.1; with sklearn's box
/// the first restart ends at -85.136 after 7 iterations), where the gradient off the bounds is small (below 1e-2: a start may stop
/// by scipy's relative-decrease rule, `ftol`, before `pgtol`).
#[test]
fn restarts_start_where_the_likelihood_is_informative_and_none_strands() {
    let (n, d) = (60, 3);
    let (x, y) = random_data(n, d, 5);
    let (yn, _, _) = standardise(&y);
    let opts = FitOptions {
        restarts: 8,
        seed: 3,
        ..FitOptions::default()
    };
    let gp = Gp::fit(&x, n, d, &y, &opts).unwrap();
    let (lo, hi) = Bounds::default().vectors(d);
    let (rlo, rhi) = restart_box(&x, n, d, &lo, &hi);
    let spread = crate::stats::column_mean_std(&x, d).1;
    for k in 0..d {
        assert!((rlo[k] - (0.1 * spread[k]).ln()).abs() < 1e-12);
        assert!((rhi[k] - (10.0 * spread[k]).ln()).abs() < 1e-12);
    }
    let noise_only = -(n as f64) / 2.0 * (1.0 + (2.0 * std::f64::consts::PI).ln());
    for (i, s) in gp.starts.iter().enumerate().skip(1) {
        let t = s.start.to_vec();
        assert!(
            t.iter()
                .zip(rlo.iter().zip(&rhi))
                .all(|(v, (a, b))| a <= v && v <= b),
            "start {i} outside the restart box: {t:?}"
        );
        assert!(
            s.lml > noise_only + 0.1 * noise_only.abs(),
            "start {i} stranded at LML {} (noise only: {noise_only})",
            s.lml
        );
        let (_, g) = log_marginal_likelihood(&x, n, d, &yn, gp.kernel, &s.hyper).unwrap();
        for (k, v) in s.hyper.to_vec().iter().enumerate() {
            if *v > lo[k] + 1e-6 && *v < hi[k] - 1e-6 {
                assert!(g[k].abs() < 1e-2, "start {i}: gradient {k} = {}", g[k]);
            }
        }
    }
}

#[test]
fn more_restarts_never_reach_a_lower_likelihood_and_the_optimum_is_stationary() {
    let (n, d) = (40, 3);
    let (x, y) = random_data(n, d, 21);
    let (yn, _, _) = standardise(&y);
    let mut last = f64::NEG_INFINITY;
    let mut prev_starts: Vec<Hyper> = Vec::new();
    for restarts in [0, 1, 3, 6] {
        let opts = FitOptions {
            restarts,
            seed: 9,
            ..FitOptions::default()
        };
        let gp = Gp::fit(&x, n, d, &y, &opts).unwrap();
        assert_eq!(gp.starts.len(), restarts + 1);
        // Same seed sequence: the earlier starts are the same points.
        for (a, b) in prev_starts.iter().zip(&gp.starts) {
            assert_eq!(a, &b.start);
        }
        prev_starts = gp.starts.iter().map(|s| s.start.clone()).collect();
        assert!(gp.lml >= last, "{restarts} restarts: {} < {last}", gp.lml);
        last = gp.lml;
        let best = gp
            .starts
            .iter()
            .map(|s| s.lml)
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(gp.lml, best);
        // At the optimum the gradient vanishes in every direction not held by a bound.
        let (_, g) = log_marginal_likelihood(&x, n, d, &yn, gp.kernel, &gp.hyper).unwrap();
        let (lo, hi) = Bounds::default().vectors(d);
        for (k, t) in gp.hyper.to_vec().iter().enumerate() {
            if *t > lo[k] + 1e-6 && *t < hi[k] - 1e-6 {
                assert!(g[k].abs() < 1e-3, "{restarts}: gradient {k} = {}", g[k]);
            }
        }
    }
}

/// A fixed data set and scikit-learn 1.9.1's numbers for it, from
/// ```python
/// rs = np.random.RandomState(0); n = 30
/// X = np.round(rs.uniform(-2, 2, (n, 2)), 6)
/// y = np.round(np.sin(1.5 * X[:, 0]) * np.cos(0.7 * X[:, 1]) + 0.2 * X[:, 1]
///              + 0.15 * rs.normal(size=n), 6)
/// k = C(1.0, (1e-5, 1e5)) * RBF(np.ones(2), (1e-5, 1e5)) + WhiteKernel(1.0, (1e-5, 1e5))
/// #   (or Matern(np.ones(2), (1e-5, 1e5), nu=2.5))
/// g = GaussianProcessRegressor(kernel=k, normalize_y=True, n_restarts_optimizer=3,
///                              alpha=0.0, random_state=0).fit(X, y)
/// g.log_marginal_likelihood(np.log([1.3, 0.8, 1.7, 0.05]), eval_gradient=True)
/// g.log_marginal_likelihood_value_
/// ```
/// (`alpha=0` drops sklearn's 1e-10 diagonal regulariser, which this crate does not add.)
const ORACLE_X: [f64; 60] = [
    0.195254, 0.860757, 0.411054, 0.179533, -0.305381, 0.583576, -0.249651, 1.567092, 1.854651,
    -0.466234, 1.1669, 0.11558, 0.272178, 1.702387, -1.715856, -1.651483, -1.919126, 1.330479,
    1.112627, 1.480049, 1.914473, 1.196634, -0.154083, 1.122117, -1.526902, 0.559684, -1.426587,
    1.778676, 0.087393, -0.341352, -0.941778, 1.096935, -0.175399, 0.273736, -1.924841, 0.470542,
    0.448383, 0.467736, 1.774992, 0.727281, -0.561968, -0.251872, 0.790525, -1.759098, 0.667067,
    0.682551, -1.15847, -1.484295, -0.738287, -0.545157, 0.280787, -0.245594, 1.953495, -1.591821,
    -1.164493, -1.354762, 0.612433, -0.986834, -0.134757, -1.022298,
];
const ORACLE_Y: [f64; 30] = [
    0.275702, 0.667631, -0.365737, -0.030584, 0.235865, 1.068071, 0.497395, -0.501637, 0.015857,
    0.748782, 0.316883, 0.008525, -0.705148, -0.172768, 0.085344, -0.551307, -0.445096, -0.074547,
    0.547358, 0.555773, -0.676047, -0.023898, 1.054947, -0.982113, -0.878885, 0.250971, -0.356507,
    -0.931817, 0.368477, -0.347549,
];

#[test]
fn matches_scikit_learn() {
    // sklearn's theta order: log constant, log lengthscales, log noise.
    let cases = [
        (
            Kernel::SquaredExp,
            -15.878302526731067,
            [-2.96152224, 5.1096439, 4.44312423, -3.13096246],
            -14.00926519002353,
        ),
        (
            Kernel::Matern52,
            -19.996887454112187,
            [-5.47898258, 6.83405269, 6.55115314, -2.40901815],
            -15.14648701938604,
        ),
    ];
    let (yn, _, _) = standardise(&ORACLE_Y);
    let h = Hyper {
        log_lengthscale: vec![0.8f64.ln(), 1.7f64.ln()],
        log_signal_var: 1.3f64.ln(),
        log_noise_var: 0.05f64.ln(),
    };
    for (kernel, lml, grad, fitted) in cases {
        let (l, g) = log_marginal_likelihood(&ORACLE_X, 30, 2, &yn, kernel, &h).unwrap();
        assert!(
            (l - lml).abs() < 1e-10 * lml.abs(),
            "{kernel:?}: {l} vs sklearn {lml}"
        );
        let ours = [g[2], g[0], g[1], g[3]];
        for k in 0..4 {
            assert!(
                (ours[k] - grad[k]).abs() < 1e-7,
                "{kernel:?} {k}: {ours:?} vs {grad:?}"
            );
        }
        let opts = FitOptions {
            kernel,
            restarts: 3,
            ..FitOptions::default()
        };
        let gp = Gp::fit(&ORACLE_X, 30, 2, &ORACLE_Y, &opts).unwrap();
        assert!(
            gp.lml >= fitted - 1e-6,
            "{kernel:?}: fitted LML {} below sklearn's {fitted}",
            gp.lml
        );
    }
}

#[test]
fn model_file_round_trip_predicts_identically() {
    let (x, y) = random_data(30, 2, 3);
    let opts = FitOptions {
        kernel: Kernel::Matern52,
        restarts: 1,
        ..FitOptions::default()
    };
    let gp = Gp::fit(&x, 30, 2, &y, &opts).unwrap();
    let text = serde_json::to_string(&gp).unwrap();
    let back: Gp = serde_json::from_str(&text).unwrap();
    assert_eq!(back.hyper, gp.hyper);
    assert_eq!(back.lml, gp.lml);
    assert_eq!(back.starts, gp.starts);
    let (xs, _) = random_data(50, 2, 4);
    assert_eq!(back.predict(&xs, 50), gp.predict(&xs, 50));
    let opts_text = serde_json::to_string(&opts).unwrap();
    assert!(opts_text.contains("\"matern52\""), "{opts_text}");
    assert_eq!(
        serde_json::from_str::<FitOptions>("{}").unwrap(),
        FitOptions::default()
    );
}

#[test]
fn jitter_escalation_warns_and_gives_up_with_an_error() {
    // Five copies of one input and negligible noise: K = ones, singular.
    let x = [0.5; 5];
    let y = [1.0, 1.1, 0.9, 1.0, 1.05];
    let h = Hyper {
        log_lengthscale: vec![0.0],
        log_signal_var: 0.0,
        log_noise_var: -700.0,
    };
    assert_eq!(
        log_marginal_likelihood(&x, 5, 1, &y, Kernel::SquaredExp, &h),
        Err(GpError::NotPositiveDefinite)
    );
    let gp = Gp::with_hyper(&x, 5, 1, &y, Kernel::SquaredExp, &h).unwrap();
    assert!(gp.jitter > 0.0 && gp.jitter <= 1e-4, "{}", gp.jitter);
    assert_eq!(gp.warnings.len(), 1);
    assert!(
        gp.warnings[0].starts_with("added jitter 1e-")
            && gp.warnings[0].contains("ill-conditioned"),
        "{:?}",
        gp.warnings
    );
    // The mean at the repeated input is the mean of its targets.
    let m = gp.predict_mean(&[0.5], 1)[0];
    assert!((m - 1.01).abs() < 1e-4, "{m}");
    // An overflowing signal variance cannot be rescued by jitter.
    let h = Hyper {
        log_signal_var: 800.0,
        log_noise_var: 0.0,
        ..h
    };
    assert!(matches!(
        Gp::with_hyper(&x, 5, 1, &y, Kernel::SquaredExp, &h),
        Err(GpError::IllConditioned(_))
    ));
}

#[test]
fn bad_input_is_an_error() {
    let o = FitOptions::default();
    assert!(matches!(
        Gp::fit(&[1.0, 2.0], 2, 1, &[1.0], &o),
        Err(GpError::Shape(_))
    ));
    assert!(matches!(
        Gp::fit(&[], 0, 1, &[], &o),
        Err(GpError::Shape(_))
    ));
    assert!(matches!(
        Gp::fit(&[1.0, f64::NAN], 2, 1, &[1.0, 2.0], &o),
        Err(GpError::NonFinite(_))
    ));
    let h = Hyper::ones(2);
    assert!(matches!(
        Gp::with_hyper(&[1.0, 2.0], 2, 1, &[1.0, 2.0], Kernel::SquaredExp, &h),
        Err(GpError::Shape(_))
    ));
    // A constant target: std 1 as in sklearn, and the fit still works.
    let gp = Gp::fit(&[0.0, 1.0, 2.0], 3, 1, &[2.0; 3], &o).unwrap();
    assert_eq!((gp.y_mean, gp.y_std), (2.0, 1.0));
    assert!((gp.predict_mean(&[0.5], 1)[0] - 2.0).abs() < 1e-6);
}

#[test]
fn evaluations_are_bitwise_independent_of_the_thread_count() {
    // The fit changes an evaluation's threads as optimiser starts finish: that must not
    // change a single bit (pairwise passes in fixed blocks, faer's parallel kernels).
    for n in [800, 1100] {
        let d = 4;
        let (x, y) = random_data(n, d, 12);
        let (yn, _, _) = standardise(&y);
        let h = Hyper {
            log_lengthscale: vec![-0.3, 0.2, 0.5, 0.0],
            log_signal_var: 0.1,
            log_noise_var: -3.0,
        };
        let mut one = Workspace::new(n, 1);
        let mut two = Workspace::new(n, 2);
        for kernel in [Kernel::SquaredExp, Kernel::Matern52] {
            let a = evaluate(&mut one, &x, n, d, &yn, kernel, &h, 0.0, true).unwrap();
            let b = evaluate(&mut two, &x, n, d, &yn, kernel, &h, 0.0, true).unwrap();
            assert_eq!(a.0.to_bits(), b.0.to_bits(), "{n} {kernel:?}");
            assert_eq!(a.1, b.1, "{n} {kernel:?}");
            assert_eq!(a.2, b.2, "{n} {kernel:?}");
        }
    }
}

#[test]
fn fit_is_deterministic_on_the_parallel_path() {
    let (n, d) = (700, 3);
    let (x, y) = random_data(n, d, 8);
    let opts = FitOptions {
        restarts: 1,
        seed: 4,
        max_iter: 30,
        ..FitOptions::default()
    };
    let a = Gp::fit(&x, n, d, &y, &opts).unwrap();
    let b = Gp::fit(&x, n, d, &y, &opts).unwrap();
    assert_eq!(a.hyper, b.hyper);
    assert_eq!(a.lml.to_bits(), b.lml.to_bits());
    let (xs, _) = random_data(700, d, 9);
    assert_eq!(a.predict(&xs, 700), b.predict(&xs, 700));
}

#[test]
fn point_prediction_gradients_match_finite_differences_and_predict() {
    // `predict_with_gradient` takes the variance's gradient from a forward and a backward
    // substitution; `predict_with_gradient_in` with at most `FEW_GRADIENT_DIMS` inputs from
    // one forward substitution with several right-hand sides, with more as the full one.
    const { assert!(super::FEW_GRADIENT_DIMS >= 2 && super::FEW_GRADIENT_DIMS < 5) };
    for d in [3, 5] {
        let n = 40;
        let (x, y) = random_data(n, d, 7);
        let mut rng = Rng::new(5);
        for kernel in [Kernel::SquaredExp, Kernel::Matern52] {
            let h = Hyper {
                log_lengthscale: (0..d).map(|j| (0.8 + 0.6 * j as f64).ln()).collect(),
                log_signal_var: 1.5f64.ln(),
                log_noise_var: 0.01f64.ln(),
            };
            let gp = Gp::with_hyper(&x, n, d, &y, kernel, &h).unwrap();
            for _ in 0..5 {
                // Near the data (where the variance is small and curved) and away from it.
                let p: Vec<f64> = (0..d).map(|_| 3.0 * rng.uniform() - 1.5).collect();
                let pp = gp.predict_with_gradient(&p);
                let (m, v) = gp.predict(&p, 1);
                assert!((pp.mean - m[0]).abs() <= 1e-12 * (1.0 + m[0].abs()));
                assert!((pp.var - v[0]).abs() <= 1e-12 * (1.0 + v[0]));
                assert!(pp.var > 0.0);
                let step = 1e-6;
                for j in 0..d {
                    let (mut a, mut b) = (p.clone(), p.clone());
                    a[j] += step;
                    b[j] -= step;
                    let (ma, va) = gp.predict(&a, 1);
                    let (mb, vb) = gp.predict(&b, 1);
                    let fd_m = (ma[0] - mb[0]) / (2.0 * step);
                    let fd_v = (va[0] - vb[0]) / (2.0 * step);
                    assert!(
                        (pp.dmean[j] - fd_m).abs() <= 1e-6 * (1.0 + fd_m.abs()),
                        "d {d} {kernel:?} dmean[{j}] {} against {fd_m}",
                        pp.dmean[j]
                    );
                    assert!(
                        (pp.dvar[j] - fd_v).abs() <= 1e-6 * (1.0 + fd_v.abs()),
                        "d {d} {kernel:?} dvar[{j}] {} against {fd_v}",
                        pp.dvar[j]
                    );
                }
                // Some inputs' gradients, by the one-pass path (two inputs) and by the
                // full one (all inputs, reordered), are those entries.
                let mut all: Vec<usize> = (0..d).rev().collect();
                all.rotate_left(1);
                for dims in [vec![d - 1, 0], all] {
                    let some = gp.predict_with_gradient_in(&p, &dims);
                    assert_eq!(some.dmean.len(), dims.len());
                    assert!((some.mean - pp.mean).abs() <= 1e-12 * (1.0 + pp.mean.abs()));
                    assert!((some.var - pp.var).abs() <= 1e-12 * (1.0 + pp.var));
                    for (c, &j) in dims.iter().enumerate() {
                        let tol = |v: f64| 1e-10 * (1.0 + v.abs());
                        assert!((some.dmean[c] - pp.dmean[j]).abs() <= tol(pp.dmean[j]));
                        assert!((some.dvar[c] - pp.dvar[j]).abs() <= tol(pp.dvar[j]));
                    }
                }
            }
            // Far from the data: the prior, mean y_mean and variance sf2 y_std^2, both flat.
            let far = gp.predict_with_gradient(&vec![100.0; d]);
            assert!((far.mean - gp.y_mean).abs() < 1e-12);
            assert!((far.var - gp.signal_var()).abs() < 1e-9 * gp.signal_var());
            assert!(far.dmean.iter().chain(&far.dvar).all(|g| *g == 0.0));
        }
    }
}
