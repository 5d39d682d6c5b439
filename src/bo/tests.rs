//! Tests of the BO engine against independent computations: reference values of erf/erfc
//! (CPython's `math`, checked with mpmath to 1 ulp), a numerical integral of the
//! improvement, and the known minimum of Branin's function.

use super::*;

/// `(x, erf(x), erfc(x))` from CPython's `math.erf`/`math.erfc` (within 1 ulp of mpmath).
const ERF_TABLE: [(f64, f64, f64); 9] = [
    (1e-08, 1.1283791670955126e-08, 0.9999999887162083),
    (0.1, 0.1124629160182849, 0.8875370839817152),
    (0.5, 0.5204998778130465, 0.4795001221869535),
    (1.0, 0.8427007929497149, 0.15729920705028513),
    (1.4999, 0.9660932516622953, 0.03390674833770473),
    (1.5, 0.9661051464753108, 0.033894853524689274),
    (2.0, 0.9953222650189527, 0.004677734981047265),
    (3.0, 0.9999779095030014, 2.209049699858544e-05),
    (4.5, 0.9999999998033839, 1.9661604415428873e-10),
];

/// `(x, erfc(x))` deep in the tail, from the same source.
const ERFC_TAIL: [(f64, f64); 4] = [
    (5.0, 1.5374597944280351e-12),
    (10.0, 2.088487583762545e-45),
    (20.0, 5.3958656116079005e-176),
    (26.0, 5.663192408856143e-296),
];

fn rel_err(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn erf_and_erfc_match_reference_values_and_symmetries() {
    for (x, e, c) in ERF_TABLE {
        assert!(rel_err(erf(x), e) < 4e-15, "erf({x}) = {} vs {e}", erf(x));
        assert!(
            rel_err(erfc(x), c) < 4e-15,
            "erfc({x}) = {} vs {c}",
            erfc(x)
        );
        assert_eq!(erf(-x), -erf(x), "erf is odd at {x}");
        assert!(
            rel_err(erfc(-x), 2.0 - c) < 4e-16,
            "erfc(-{x}) = {} vs {}",
            erfc(-x),
            2.0 - c
        );
    }
    for (x, c) in ERFC_TAIL {
        assert!(
            rel_err(erfc(x), c) < 4e-15,
            "erfc({x}) = {} vs {c}",
            erfc(x)
        );
    }
    assert_eq!(erf(0.0), 0.0);
    assert_eq!(erfc(0.0), 1.0);
    assert_eq!(erf(f64::INFINITY), 1.0);
    assert_eq!(erf(f64::NEG_INFINITY), -1.0);
    assert_eq!(erfc(f64::INFINITY), 0.0);
    assert_eq!(erfc(f64::NEG_INFINITY), 2.0);
    assert!(erf(f64::NAN).is_nan() && erfc(f64::NAN).is_nan());
    // Phi in the lower tail: Phi(-10) = erfc(10 / sqrt 2) / 2 = 7.619853024160527e-24.
    assert!(rel_err(norm_cdf(-10.0), 7.619853024160527e-24) < 1e-14);
    assert_eq!(norm_cdf(0.0), 0.5);
}

/// `E[max(t - f, 0)]`, `f ~ N(mu, sigma^2)`, `t = f_best - xi`, by composite Simpson over
/// `[mu - 10 sigma, t]`, where the integrand is smooth (it is 0 above `t`).
fn ei_by_quadrature(mu: f64, sigma: f64, f_best: f64, xi: f64) -> f64 {
    let t = f_best - xi;
    let a = mu - 10.0 * sigma;
    if t <= a {
        return 0.0;
    }
    let g = |f: f64| (t - f) * norm_pdf((f - mu) / sigma) / sigma;
    let n = 20_000;
    let h = (t - a) / n as f64;
    let mut s = g(a) + g(t);
    for i in 1..n {
        s += if i % 2 == 1 { 4.0 } else { 2.0 } * g(a + i as f64 * h);
    }
    s * h / 3.0
}

#[test]
fn expected_improvement_matches_the_integral_and_its_limits() {
    let cases = [
        (0.0, 1.0, 0.0, 0.0),
        (0.3, 0.2, 0.1, 0.01),
        (-1.0, 0.5, 0.5, 0.0),
        (2.0, 0.7, 0.0, 0.01),
        (5.0, 1.0, 0.0, 0.0),
        (1.0, 3.0, -2.0, 0.1),
    ];
    for (mu, sigma, f_best, xi) in cases {
        let closed = expected_improvement(mu, sigma, f_best, xi);
        let quad = ei_by_quadrature(mu, sigma, f_best, xi);
        assert!(
            (closed - quad).abs() <= 1e-10 * (1.0 + quad.abs()) && closed > 0.0,
            "EI({mu}, {sigma}, {f_best}, {xi}): closed form {closed}, quadrature {quad}"
        );
    }
    // sigma = 0: no improvement is expected unless the mean itself improves by xi.
    assert_eq!(expected_improvement(1.0, 0.0, 1.0, 0.01), 0.0);
    assert_eq!(expected_improvement(0.995, 0.0, 1.0, 0.01), 0.0);
    assert_eq!(expected_improvement(3.0, 0.0, 1.0, 0.0), 0.0);
    assert!((expected_improvement(0.5, 0.0, 1.0, 0.01) - 0.49).abs() < 1e-15);
    // dEI/dsigma = phi(z) > 0: increasing in sigma at a fixed mean (from sigma = 0.5 on,
    // where the increments are well above the resolution of EI itself).
    for mu in [-1.0, 0.0, 0.5, 3.0] {
        let limit = expected_improvement(mu, 0.0, 0.0, 0.01);
        let mut prev = expected_improvement(mu, 0.5, 0.0, 0.01);
        assert!(prev >= limit, "EI below its sigma = 0 limit at mu = {mu}");
        for k in 6..=50 {
            let sigma = 0.1 * k as f64;
            let e = expected_improvement(mu, sigma, 0.0, 0.01);
            assert!(
                e > prev,
                "EI not increasing in sigma at mu = {mu}, sigma = {sigma}"
            );
            prev = e;
        }
    }
    // Far in the tail EI is tiny but positive and never negative.
    let e = expected_improvement(30.0, 1.0, 0.0, 0.0);
    assert!((0.0..1e-190).contains(&e), "EI(30, 1, 0) = {e}");
}

fn branin(x: &[f64]) -> f64 {
    use std::f64::consts::PI;
    let (a, b, c) = (1.0, 5.1 / (4.0 * PI * PI), 5.0 / PI);
    let (r, s, t) = (6.0, 10.0, 1.0 / (8.0 * PI));
    a * (x[1] - b * x[0] * x[0] + c * x[0] - r).powi(2) + s * (1.0 - t) * x[0].cos() + s
}

const BRANIN_MIN: f64 = 0.397_887_357_729_738;

fn branin_space() -> Space {
    Space::new(vec![-5.0, 0.0], vec![10.0, 15.0]).unwrap()
}

#[test]
fn finds_the_branin_minimum_and_beats_random_search() {
    let seed = 0;
    let budget = 40;
    let opts = BoOptions {
        seed,
        ..BoOptions::default()
    };
    let res = minimize(branin, branin_space(), budget, opts).unwrap();
    assert_eq!(res.history.len(), budget);
    let (_, bo_best) = res.best.clone().unwrap();
    let first_hit = res
        .history
        .iter()
        .position(|(_, y)| *y <= BRANIN_MIN + 0.05)
        .map(|i| i + 1);
    // Random search with the same budget and seed.
    let mut rng = Rng::new(seed);
    let random_best = (0..budget)
        .map(|_| branin(&[-5.0 + 15.0 * rng.uniform(), 15.0 * rng.uniform()]))
        .fold(f64::INFINITY, f64::min);
    let msg = format!(
        "BO best {bo_best} (within 0.05 after {first_hit:?} evaluations), random search \
         best {random_best}, optimum {BRANIN_MIN}"
    );
    eprintln!("{msg}");
    assert!(bo_best - BRANIN_MIN < 0.05, "{msg}");
    assert!(
        random_best - BRANIN_MIN > 0.05 && random_best > bo_best,
        "{msg}"
    );
    assert!(res.warnings.is_empty(), "{:?}", res.warnings);
}

#[test]
fn recommendation_under_noise_lands_near_the_minimum() {
    let mut noise = Rng::new(5);
    let f = |x: &[f64]| (x[0] - 0.3).powi(2) + 0.01 * noise.normal();
    let space = Space::new(vec![-1.0], vec![1.0]).unwrap();
    let opts = BoOptions {
        seed: 2,
        ..BoOptions::default()
    };
    let res = minimize(f, space, 25, opts).unwrap();
    let (x, mean) = res.recommended.unwrap();
    assert!(
        (x[0] - 0.3).abs() < 0.05,
        "recommended {x:?} (posterior mean {mean}), best observed {:?}",
        res.best
    );
}

fn bits(h: &[(Vec<f64>, f64)]) -> Vec<(Vec<u64>, u64)> {
    h.iter()
        .map(|(x, y)| (x.iter().map(|v| v.to_bits()).collect(), y.to_bits()))
        .collect()
}

#[test]
fn same_seed_same_history_other_seed_other_history() {
    let run = |seed| {
        let opts = BoOptions {
            seed,
            ..BoOptions::default()
        };
        minimize(branin, branin_space(), 12, opts).unwrap().history
    };
    let a = run(3);
    let b = run(3);
    let c = run(4);
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(bits(&a[..5]), bits(&c[..5]), "the initial designs differ");
    assert_ne!(bits(&a[5..]), bits(&c[5..]), "the proposals differ");
}

#[test]
fn asked_points_stay_in_the_box_even_when_the_optimum_is_a_corner() {
    // Minimum at the corner (lo_0, lo_1, hi_2); widths from 1e-3 to 5.
    let space = Space::new(vec![-2.0, 10.0, -1e-3], vec![3.0, 10.5, 0.0]).unwrap();
    let f = |x: &[f64]| x[0] + 10.0 * (x[1] - 10.0) - 1e3 * x[2];
    let opts = BoOptions {
        seed: 9,
        ..BoOptions::default()
    };
    let mut opt = Optimizer::new(space.clone(), opts).unwrap();
    for _ in 0..20 {
        let x = opt.ask();
        assert!(space.contains(&x), "asked {x:?}");
        let y = f(&x);
        opt.tell(x, y).unwrap();
    }
    let (x, _) = opt.best().unwrap();
    assert!(
        x[0] - (-2.0) < 0.05 && x[1] - 10.0 < 0.005 && -x[2] < 1e-5,
        "best {x:?} far from the corner"
    );
}

#[test]
fn invalid_spaces_options_and_points_are_rejected() {
    for (lo, hi, what) in [
        (vec![0.0], vec![0.0], "dimension 0"),
        (vec![0.0, 1.0], vec![1.0, 0.5], "dimension 1"),
        (vec![f64::NAN], vec![1.0], "dimension 0"),
        (vec![0.0], vec![f64::INFINITY], "dimension 0"),
        (vec![-f64::MAX], vec![f64::MAX], "dimension 0"),
        (vec![0.0], vec![1.0, 2.0], "as many"),
        (vec![], vec![], "at least one"),
    ] {
        let err = Space::new(lo.clone(), hi.clone()).unwrap_err().to_string();
        assert!(err.contains(what), "[{lo:?}, {hi:?}]: {err}");
    }
    let space = Space::new(vec![0.0], vec![1.0]).unwrap();
    for (opts, what) in [
        (
            BoOptions {
                initial: 0,
                ..BoOptions::default()
            },
            "initial",
        ),
        (
            BoOptions {
                candidates: 0,
                ..BoOptions::default()
            },
            "candidate",
        ),
        (
            BoOptions {
                xi: f64::NAN,
                ..BoOptions::default()
            },
            "xi",
        ),
        (
            BoOptions {
                xi: -0.1,
                ..BoOptions::default()
            },
            "xi",
        ),
    ] {
        let err = Optimizer::new(space.clone(), opts)
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains(what), "{err}");
    }
    let mut opt = Optimizer::new(space, BoOptions::default()).unwrap();
    assert!(opt.tell(vec![1.5], 0.0).is_err());
    assert!(opt.tell(vec![0.5, 0.5], 0.0).is_err());
    assert!(opt.tell(vec![f64::NAN], 0.0).is_err());
    assert!(opt.history().is_empty());
}

#[test]
fn failed_evaluations_count_as_the_worst_value_seen() {
    // The objective fails (NaN) right of 0.5, with its minimum at 0.4 just beside the failure.
    let f = |x: &[f64]| {
        if x[0] > 0.5 {
            f64::NAN
        } else {
            (x[0] - 0.4).powi(2)
        }
    };
    let space = Space::new(vec![0.0], vec![1.0]).unwrap();
    let opts = BoOptions {
        seed: 1,
        ..BoOptions::default()
    };
    let mut opt = Optimizer::new(space, opts).unwrap();
    for _ in 0..15 {
        let x = opt.ask();
        let y = f(&x);
        opt.tell(x, y).unwrap();
    }
    let h = opt.history();
    let worst = h
        .iter()
        .map(|(_, y)| *y)
        .filter(|y| y.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    let gp = opt.model().unwrap();
    let failed: Vec<usize> = (0..h.len()).filter(|&i| h[i].1.is_nan()).collect();
    // The Latin hypercube puts one point in each fifth, so two of them fail.
    assert!(failed.len() >= 2, "{h:?}");
    for i in failed {
        assert_eq!(gp.y[i], worst, "target of failed point {i}");
    }
    let (x, y) = opt.best().unwrap();
    assert!(y.is_finite() && (x[0] - 0.4).abs() < 0.02, "best {x:?} {y}");
}

#[test]
fn ask_repeats_until_told_and_the_design_is_a_latin_hypercube() {
    let space = Space::new(vec![0.0, 0.0], vec![1.0, 1.0]).unwrap();
    let mut opt = Optimizer::new(space, BoOptions::default()).unwrap();
    let a = opt.ask();
    assert_eq!(opt.ask(), a);
    opt.tell(a.clone(), 1.0).unwrap();
    assert_ne!(opt.ask(), a);

    let (m, d) = (7, 3);
    let design = latin_hypercube(m, d, &mut Rng::new(4));
    for k in 0..d {
        let mut slices: Vec<usize> = (0..m)
            .map(|i| (design[i * d + k] * m as f64) as usize)
            .collect();
        slices.sort_unstable();
        assert_eq!(slices, (0..m).collect::<Vec<_>>(), "dimension {k}");
    }
}

/// An optimiser on Branin (unit-cube coordinates) told `n` points of its design, with a
/// fitted model.
fn branin_optimizer(n: usize) -> Optimizer {
    let opts = BoOptions {
        initial: n,
        seed: 3,
        ..BoOptions::default()
    };
    let mut opt = Optimizer::new(branin_space(), opts).unwrap();
    for _ in 0..n {
        let x = opt.ask();
        let y = branin(&x);
        opt.tell(x, y).unwrap();
    }
    assert!(opt.model().is_some());
    opt
}

#[test]
fn ei_gradient_matches_finite_differences() {
    let opt = branin_optimizer(8);
    let gp = opt.model().unwrap();
    let f_best = Optimizer::f_best_standardised(gp);
    let mut rng = Rng::new(11);
    let mut checked = 0;
    for _ in 0..40 {
        let u = [rng.uniform(), rng.uniform()];
        let (ei, grad) = opt.ei_with_gradient(gp, f_best, &u);
        // The batched and the one-point prediction sum in different orders.
        let batched = opt.ei_batch(gp, &u, 1)[0];
        assert!(
            (ei - batched).abs() <= 1e-9 * ei + 1e-15,
            "EI {ei} against {batched}"
        );
        if ei < 1e-8 {
            continue;
        }
        checked += 1;
        for k in 0..2 {
            let h = 1e-5;
            let (mut a, mut b) = (u, u);
            a[k] += h;
            b[k] -= h;
            let fd = (opt.ei_batch(gp, &a, 1)[0] - opt.ei_batch(gp, &b, 1)[0]) / (2.0 * h);
            let scale = grad[k].abs().max(fd.abs()).max(1e-3 * ei);
            assert!(
                (grad[k] - fd).abs() <= 1e-4 * scale,
                "u {u:?} input {k}: analytic {} against finite difference {fd}",
                grad[k]
            );
        }
    }
    assert!(checked >= 10, "only {checked} points with improvement");
}

#[test]
fn polish_climbs_to_the_grid_maximum_of_the_expected_improvement() {
    let opt = branin_optimizer(8);
    let gp = opt.model().unwrap();
    let f_best = Optimizer::f_best_standardised(gp);
    // EI on a 201 x 201 grid of the unit square; its maximum and where it is.
    let k = 201;
    let grid: Vec<f64> = (0..k * k)
        .flat_map(|i| {
            [
                (i / k) as f64 / (k - 1) as f64,
                (i % k) as f64 / (k - 1) as f64,
            ]
        })
        .collect();
    let ei = opt.ei_batch(gp, &grid, k * k);
    let best = (0..k * k).max_by(|&a, &b| ei[a].total_cmp(&ei[b])).unwrap();
    // Start five grid steps away (towards the square's centre) and polish.
    let step = 5.0 / (k - 1) as f64;
    let start: Vec<f64> = grid[2 * best..2 * best + 2]
        .iter()
        .map(|&v| if v > 0.5 { v - step } else { v + step })
        .collect();
    let e0 = opt.ei_batch(gp, &start, 1)[0];
    let (u, e) = opt.polish(gp, f_best, start.clone(), e0);
    assert!(e >= e0 && u.iter().all(|v| (0.0..=1.0).contains(v)));
    assert!((e - opt.ei_batch(gp, &u, 1)[0]).abs() <= 1e-9 * e);
    assert!(
        e >= ei[best] * (1.0 - 1e-9),
        "polished EI {e} at {u:?} below the grid's {} at {:?} (start {start:?}, {e0})",
        ei[best],
        &grid[2 * best..2 * best + 2]
    );
    // A start without improvement is returned unchanged.
    assert_eq!(
        opt.polish(gp, f_best, vec![0.5, 0.5], 0.0),
        (vec![0.5, 0.5], 0.0)
    );
}
