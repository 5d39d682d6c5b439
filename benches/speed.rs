//! `cargo bench`: the speed requirements of the foundation, measured side by side with the
//! reference a user would pick instead.
//!
//! - plant control steps per second on one core, realistic preset (target >= 200 000);
//! - k-means on 100 000 x 10 points, k = 100, one init, against scikit-learn's KMeans on the
//!   same data (target: no slower). sklearn runs when `python3 -c "import sklearn"` works.
//! - exact GP fit (constant x RBF-ARD + white noise, 2 restarts) on N = 100 .. 2000 points of
//!   10 inputs against scikit-learn's GaussianProcessRegressor, and mean + variance
//!   prediction at 10 000 points (targets: fit >= 10x faster at an equal or higher log
//!   marginal likelihood; prediction no slower). `PAM_GP_BENCH_N=100,500` picks the sizes.
//! - the diagnosis on an arm the model does not know (issue 12): the default calibration of
//!   2 min of 100 Hz data from a perturbed arm (target <= 60 s on 2 cores), and `pam
//!   diagnose` with every candidate refitted on 60 s of training and 30 s of test data
//!   (target <= 2 min). `cargo bench -- diagnosis` runs it alone.
//! - `pam fit-gp` on pipeline data against scikit-learn on the very matrices of its model
//!   files, for s1, s4, s5 at N = 200, 500, 1000 (issue 14: pam's LML at least sklearn's on
//!   every joint, >= 10x faster). Long; only `cargo bench --bench speed -- gp-pipeline`.

use std::time::Instant;

use pam::cluster::{benchmark_data, kmeans};
use pam::control::{run, Driver, Excitation};
use pam::gp::{FitOptions, Gp};
use pam::plant::{Plant, PlantConfig, SimArm};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn bench_plant() {
    let cfg = PlantConfig::preset("realistic").unwrap();
    let steps = 200_000;
    // The plant alone: commands precomputed from the broadband excitation.
    let exc = Excitation::new(pam::control::excite::Kind::Random, steps as f64 * 0.01, 0);
    let cmds: Vec<[f64; 8]> = (0..steps)
        .map(|k| exc.at(k as f64 * 0.01, &[0.3; 8], &[3.0; 8]))
        .collect();
    let times: Vec<f64> = (0..3)
        .map(|_| {
            let mut arm = SimArm::new(&cfg, 0);
            let start = Instant::now();
            let mut sum = 0.0;
            for c in &cmds {
                arm.step(c);
                sum += arm.observe().q[2];
            }
            let s = start.elapsed().as_secs_f64();
            assert!(sum.is_finite());
            s
        })
        .collect();
    let s = median(times);
    println!(
        "plant_realistic: {steps} control steps (1 ms substeps) in {s:.3} s = {:.0} steps/s ({:.0}x real time)",
        steps as f64 / s,
        steps as f64 * 0.01 / s
    );
    // The whole recording loop: excitation, plant, table.
    let times: Vec<f64> = (0..3)
        .map(|_| {
            let mut arm = SimArm::new(&cfg, 0);
            let mut driver = Driver::OpenLoop(Excitation::new(
                pam::control::excite::Kind::Random,
                steps as f64 * 0.01,
                0,
            ));
            let start = Instant::now();
            let table = run(&mut arm, &mut driver, steps, |_| {});
            let s = start.elapsed().as_secs_f64();
            assert_eq!(table.nrows(), steps);
            s
        })
        .collect();
    let s = median(times);
    println!(
        "record_loop: {steps} rows (excitation + plant + table) in {s:.3} s = {:.0} rows/s",
        steps as f64 / s
    );
}

fn bench_kmeans() {
    let (n, d, k) = (100_000, 10, 100);
    let x = benchmark_data(n, d, 0);
    let mut last = None;
    let times: Vec<f64> = (0..3)
        .map(|_| {
            let start = Instant::now();
            let r = kmeans(&x, n, d, k, 0, 300, 1e-4).unwrap();
            let s = start.elapsed().as_secs_f64();
            last = Some(r);
            s
        })
        .collect();
    let r = last.unwrap();
    let ours = median(times);
    println!(
        "kmeans_pam: {n} x {d}, k = {k}: {ours:.3} s, inertia {:.1}, {} iterations",
        r.inertia, r.iterations
    );
    let have_sklearn = std::process::Command::new("python3")
        .args(["-c", "import sklearn"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !have_sklearn {
        println!("kmeans_sklearn: skipped (pip install scikit-learn to compare)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("kmeans.f64");
    let bytes: Vec<u8> = x.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&path, bytes).unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/kmeans_sklearn.py");
    // Without this machine's OpenBLAS overrides, which slow a current numpy.
    let out = std::process::Command::new("python3")
        .env_remove("OPENBLAS_CORETYPE")
        .env_remove("OPENBLAS_L2_SIZE")
        .arg(script)
        .arg(&path)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .find(|l| l.starts_with("sklearn_kmeans_seconds"));
    match line.and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok()) {
        Some(theirs) => println!(
            "{}\nkmeans_ratio: sklearn / pam = {:.2}x",
            line.unwrap(),
            theirs / ours
        ),
        None => println!(
            "kmeans_sklearn: failed: {}",
            String::from_utf8_lossy(&out.stderr)
        ),
    }
}

/// A smooth function of 10 inputs with graded relevance plus an interaction, noise 0.1:
/// `f(x) = sum_k 0.8^k sin(2 x_k) + 0.3 x_0 x_1`, `x ~ U(-1, 1)^10`.
fn gp_bench_data(n: usize, d: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    // Point by point (inputs, then the target's noise), so that the first N points are the
    // same whatever the total.
    let mut rng = pam::rng::Rng::new(seed);
    let mut x = Vec::with_capacity(n * d);
    let mut y = Vec::with_capacity(n);
    for _ in 0..n {
        let r: Vec<f64> = (0..d).map(|_| 2.0 * rng.uniform() - 1.0).collect();
        let f: f64 = r
            .iter()
            .enumerate()
            .map(|(k, v)| 0.8f64.powi(k as i32) * (2.0 * v).sin())
            .sum();
        y.push(f + 0.3 * r[0] * r[1] + 0.1 * rng.normal());
        x.extend(r);
    }
    (x, y)
}

fn f64_file(path: &std::path::Path, v: &[f64]) {
    let bytes: Vec<u8> = v.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(path, bytes).unwrap();
}

fn bench_gp() {
    let (d, m, restarts) = (10, 10_000, 2);
    let sizes: Vec<usize> = std::env::var("PAM_GP_BENCH_N")
        .ok()
        .map(|s| s.split(',').filter_map(|t| t.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![100, 500, 1000, 2000]);
    let nmax = sizes.iter().copied().max().unwrap_or(0);
    let (x, y) = gp_bench_data(nmax, d, 0);
    let (xs, _) = gp_bench_data(m, d, 1);
    let dir = tempfile::tempdir().unwrap();
    f64_file(&dir.path().join("gp_xs.f64"), &xs);
    let opts = FitOptions {
        restarts,
        ..FitOptions::default()
    };
    let reference = if std::env::var_os("PAM_BENCH_NO_REFERENCE").is_some() {
        println!("gp_sklearn: skipped (PAM_BENCH_NO_REFERENCE is set)");
        false
    } else if !std::process::Command::new("python3")
        .args(["-c", "import sklearn"])
        .output()
        .is_ok_and(|o| o.status.success())
    {
        println!("gp_sklearn: skipped (pip install scikit-learn to compare)");
        false
    } else {
        true
    };
    let mut rows = Vec::new();
    // Each size: pam's fit, then scikit-learn's on the same files right after, so that the
    // two of a row meet the same load on this shared machine.
    for &n in &sizes {
        f64_file(&dir.path().join(format!("gp_x_{n}.f64")), &x[..n * d]);
        f64_file(&dir.path().join(format!("gp_y_{n}.f64")), &y[..n]);
        let start = Instant::now();
        let gp = Gp::fit(&x[..n * d], n, d, &y[..n], &opts).unwrap();
        let fit_s = start.elapsed().as_secs_f64();
        let start = Instant::now();
        let (mean, var) = gp.predict(&xs, m);
        let pred_s = start.elapsed().as_secs_f64();
        assert!(mean.iter().chain(&var).all(|v| v.is_finite()));
        let evals: usize = gp.starts.iter().map(|s| s.evaluations).sum();
        let per_start: Vec<String> = gp
            .starts
            .iter()
            .map(|s| format!("{:.3} ({} it, {} ev)", s.lml, s.iterations, s.evaluations))
            .collect();
        println!(
            "gp_pam: N = {n} x {d}, {restarts} restarts: fit {fit_s:.3} s ({evals} evaluations, \
             start LMLs [{}]), LML {:.4}; predict {m}: {pred_s:.3} s",
            per_start.join(", "),
            gp.lml
        );
        if !reference {
            continue;
        }
        let script = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/gp_sklearn.py");
        // Without this machine's OpenBLAS overrides, which slow a current numpy.
        let out = std::process::Command::new("python3")
            .env_remove("OPENBLAS_CORETYPE")
            .env_remove("OPENBLAS_L2_SIZE")
            .arg(script)
            .arg(dir.path())
            .arg(d.to_string())
            .arg(restarts.to_string())
            .arg(n.to_string())
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        print!("{text}");
        let field = |name: &str| -> Option<f64> {
            let mut it = text
                .lines()
                .find(|l| l.starts_with("sklearn_gp"))?
                .split_whitespace();
            it.position(|w| w == name)?;
            it.next()?.parse().ok()
        };
        match (field("fit_seconds"), field("lml"), field("predict_seconds")) {
            (Some(sk_fit), Some(sk_lml), Some(sk_pred)) => rows.push(format!(
                "gp_table: {n} | {fit_s:.3} | {sk_fit:.3} | {:.1}x | {:.4} | {sk_lml:.4} | \
                 {pred_s:.3} | {sk_pred:.3} | {:.1}x",
                sk_fit / fit_s,
                gp.lml,
                sk_pred / pred_s
            )),
            _ => println!(
                "gp_sklearn: N = {n} failed: {}",
                String::from_utf8_lossy(&out.stderr)
            ),
        }
    }
    if !rows.is_empty() {
        println!(
            "gp_table: N | pam fit s | sklearn fit s | ratio | pam LML | sklearn LML | \
             pam predict s | sklearn predict s | ratio"
        );
        for r in rows {
            println!("{r}");
        }
    }
}

/// Branin (2-D, minimum 0.397887) and Hartmann-6 (minimum -3.32237), the standard BO test
/// functions.
fn branin(x: &[f64]) -> f64 {
    use std::f64::consts::PI;
    let (b, c, t) = (5.1 / (4.0 * PI * PI), 5.0 / PI, 1.0 / (8.0 * PI));
    (x[1] - b * x[0] * x[0] + c * x[0] - 6.0).powi(2) + 10.0 * (1.0 - t) * x[0].cos() + 10.0
}

fn hartmann6(x: &[f64]) -> f64 {
    const A: [[f64; 6]; 4] = [
        [10.0, 3.0, 17.0, 3.5, 1.7, 8.0],
        [0.05, 10.0, 17.0, 0.1, 8.0, 14.0],
        [3.0, 3.5, 1.7, 10.0, 17.0, 8.0],
        [17.0, 8.0, 0.05, 10.0, 0.1, 14.0],
    ];
    const P: [[f64; 6]; 4] = [
        [1312.0, 1696.0, 5569.0, 124.0, 8283.0, 5886.0],
        [2329.0, 4135.0, 8307.0, 3736.0, 1004.0, 9991.0],
        [2348.0, 1451.0, 3522.0, 2883.0, 3047.0, 6650.0],
        [4047.0, 8828.0, 8732.0, 5743.0, 1091.0, 381.0],
    ];
    const ALPHA: [f64; 4] = [1.0, 1.2, 3.0, 3.2];
    -(0..4)
        .map(|i| {
            let s: f64 = (0..6)
                .map(|k| A[i][k] * (x[k] - 1e-4 * P[i][k]).powi(2))
                .sum();
            ALPHA[i] * (-s).exp()
        })
        .sum::<f64>()
}

/// One optimiser run: the best value after each evaluation and the seconds the optimiser
/// itself spent (ask + tell, the objective excluded).
struct BoRun {
    trace: Vec<f64>,
    secs: f64,
}

/// A design both optimisers are told before their own proposals: `k` points uniform in the
/// box from the bench's own generator (neither optimiser's design), with their values.
fn shared_design(
    f: &dyn Fn(&[f64]) -> f64,
    lo: &[f64],
    hi: &[f64],
    k: usize,
    seed: u64,
) -> Vec<(Vec<f64>, f64)> {
    let mut rng = pam::rng::Rng::new(1000 + seed);
    (0..k)
        .map(|_| {
            let x: Vec<f64> = lo
                .iter()
                .zip(hi)
                .map(|(a, b)| a + (b - a) * rng.uniform())
                .collect();
            let y = f(&x);
            (x, y)
        })
        .collect()
}

/// pam's ask/tell optimiser: told `told` first (their values counted in the trace), then
/// asking for the rest of the budget.
fn pam_bo_run(
    f: &dyn Fn(&[f64]) -> f64,
    lo: &[f64],
    hi: &[f64],
    budget: usize,
    initial: usize,
    seed: u64,
    told: &[(Vec<f64>, f64)],
) -> BoRun {
    use pam::bo::{BoOptions, Optimizer, Space};
    let env = |k: &str| std::env::var(k).ok().and_then(|s| s.parse().ok());
    let defaults = BoOptions::default();
    let opts = BoOptions {
        initial,
        seed,
        candidates: env("PAM_BO_BENCH_CANDIDATES").unwrap_or(defaults.candidates),
        polish: env("PAM_BO_BENCH_POLISH").unwrap_or(defaults.polish),
        ..defaults
    };
    let mut opt =
        Optimizer::new(Space::new(lo.to_vec(), hi.to_vec()).expect("box"), opts).expect("options");
    let (mut best, mut trace, mut secs) = (f64::INFINITY, Vec::new(), 0.0);
    for (x, y) in told {
        let t0 = Instant::now();
        opt.tell(x.clone(), *y).expect("tell");
        secs += t0.elapsed().as_secs_f64();
        best = best.min(*y);
        trace.push(best);
    }
    for _ in told.len()..budget {
        let t0 = Instant::now();
        let x = opt.ask();
        secs += t0.elapsed().as_secs_f64();
        let y = f(&x);
        let t0 = Instant::now();
        opt.tell(x, y).expect("tell");
        secs += t0.elapsed().as_secs_f64();
        best = best.min(y);
        trace.push(best);
    }
    BoRun { trace, secs }
}

/// scikit-optimize's ask/tell `Optimizer` (GP, EI, as `gp_minimize` builds it), driven over
/// a pipe by `benches/bo_skopt.py`; the objective runs here. `None` if skopt is missing.
fn skopt_bo_run(
    f: &dyn Fn(&[f64]) -> f64,
    lo: &[f64],
    hi: &[f64],
    budget: usize,
    initial: usize,
    seed: u64,
    told: &[(Vec<f64>, f64)],
) -> Option<BoRun> {
    use std::io::{BufRead, Write};
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/bo_skopt.py");
    let mut child = std::process::Command::new("python3")
        .arg(script)
        .args([budget.to_string(), initial.to_string(), seed.to_string()])
        .args(lo.iter().zip(hi).map(|(a, b)| format!("{a:?},{b:?}")))
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .ok()?;
    let mut stdin = child.stdin.take()?;
    let mut lines = std::io::BufReader::new(child.stdout.take()?).lines();
    let (mut best, mut trace) = (f64::INFINITY, Vec::new());
    writeln!(stdin, "told {}", told.len()).ok()?;
    for (x, y) in told {
        let xs: Vec<String> = x.iter().map(|v| format!("{v:?}")).collect();
        writeln!(stdin, "{},{y:?}", xs.join(",")).ok()?;
        best = best.min(*y);
        trace.push(best);
    }
    for _ in told.len()..budget {
        let line = lines.next()?.ok()?;
        let x: Vec<f64> = line
            .split(',')
            .map(|v| v.trim().parse().unwrap_or(f64::NAN))
            .collect();
        let y = f(&x);
        writeln!(stdin, "{y:?}").ok()?;
        best = best.min(y);
        trace.push(best);
    }
    let secs = lines
        .next()?
        .ok()?
        .trim_start_matches("seconds ")
        .parse::<f64>()
        .ok()?;
    let _ = child.wait();
    Some(BoRun { trace, secs })
}

/// The joint-tuning objective of `pam tune-bo` that the BO benches minimise: joint 1's 7
/// gains (the other joints hand-tuned) tracking the hitting motion for 6 s on the realistic
/// arm (plant seed 7), the log of the Eq. 2.18 loss.
fn joint_tuning_objective() -> impl Fn(&[f64]) -> f64 {
    use pam::tune::{track, Weights};
    let cfg = PlantConfig::preset("realistic").expect("preset");
    let reference = pam::control::Reference::named("hit").expect("hit");
    let hand = pam::control::pid::hand_tuned();
    move |x: &[f64]| {
        let mut g = hand;
        g[1] = pam::control::JointGains::from_array(std::array::from_fn(|k| x[k]));
        track(&cfg, &g, &reference, 6.0, 1, 7)
            .weighted(&Weights::default())
            .max(1e-300)
            .ln()
    }
}

/// pam's BO against scikit-optimize (EI) on Branin, Hartmann-6 and the joint-tuning
/// objective of `pam tune-bo` (joint 1 on the realistic arm, the other joints hand-tuned,
/// the hitting motion, log of the Eq. 2.18 loss): same budget, 10 initial points, seeds
/// F..F+S (`PAM_BO_BENCH_FIRST_SEED`, default 0, and `PAM_BO_BENCH_SEEDS`, default 10), in
/// two set-ups:
///
/// - own design: each optimiser starts from its own 10 random points (pam a Latin
///   hypercube, skopt uniform), which is what a user of either gets;
/// - shared design: both are told the same 10 uniform points first, so that what differs
///   after evaluation 10 is the BO alone.
///
/// Printed: the mean best value after 10, 20, ... evaluations (for the tuning objective the
/// geometric mean of the loss), in how many seeds pam's best is at least as good, and the
/// optimiser's own seconds per iteration. `PAM_BO_BENCH_CASES` (branin, hartmann6,
/// joint-tuning) and `PAM_BO_BENCH_DESIGNS` (own, shared) pick a part, comma-separated;
/// `PAM_BO_BENCH_BUDGET` replaces every picked case's budget, `PAM_BO_BENCH_CANDIDATES` and
/// `PAM_BO_BENCH_POLISH` pam's `BoOptions::candidates` and `polish`. Beside the means, the
/// paired difference pam - skopt per seed (of the log loss for the tuning objective) with
/// its standard error says whether a gap is larger than the seeds' scatter. With
/// `PAM_BENCH_NO_REFERENCE` set, skopt is not run and pam's per-seed traces are printed
/// (`bo_seed_pam:`), to pair with skopt's `bo_seed:` lines of an earlier run (skopt is
/// seeded: the same seed gives the same trace).
fn bench_bo() {
    let nseeds: u64 = std::env::var("PAM_BO_BENCH_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    let first_seed: u64 = std::env::var("PAM_BO_BENCH_FIRST_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let tuning = joint_tuning_objective();
    let (tlo, thi): (Vec<f64>, Vec<f64>) = pam::tune::DEFAULT_BOUNDS.iter().copied().unzip();
    type Case<'a> = (
        &'a str,
        &'a dyn Fn(&[f64]) -> f64,
        Vec<f64>,
        Vec<f64>,
        usize,
        bool,
    );
    let cases: Vec<Case> = vec![
        (
            "branin",
            &branin,
            vec![-5.0, 0.0],
            vec![10.0, 15.0],
            40,
            false,
        ),
        (
            "hartmann6",
            &hartmann6,
            vec![0.0; 6],
            vec![1.0; 6],
            60,
            false,
        ),
        ("joint-tuning", &tuning, tlo, thi, 60, true),
    ];
    let initial = 10;
    let reference_wanted = std::env::var_os("PAM_BENCH_NO_REFERENCE").is_none();
    // `PAM_BO_BENCH_CASES=joint-tuning` and `PAM_BO_BENCH_DESIGNS=own` pick a part.
    let picked = |var: &str, name: &str| {
        std::env::var(var).map_or(true, |v| v.split(',').any(|c| name.starts_with(c.trim())))
    };
    let mut table = Vec::new();
    let budget_override: Option<usize> = std::env::var("PAM_BO_BENCH_BUDGET")
        .ok()
        .and_then(|s| s.parse().ok());
    for (name, f, lo, hi, budget, geometric) in &cases {
        if !picked("PAM_BO_BENCH_CASES", name) {
            continue;
        }
        let budget = &budget_override.unwrap_or(*budget).max(initial);
        for shared in [false, true] {
            let design = if shared {
                "shared design"
            } else {
                "own design"
            };
            if !picked("PAM_BO_BENCH_DESIGNS", design) {
                continue;
            }
            let (mut ours, mut theirs) = (Vec::new(), Vec::new());
            for seed in first_seed..first_seed + nseeds {
                let told = if shared {
                    shared_design(*f, lo, hi, initial, seed)
                } else {
                    Vec::new()
                };
                ours.push(pam_bo_run(*f, lo, hi, *budget, initial, seed, &told));
                if reference_wanted {
                    match skopt_bo_run(*f, lo, hi, *budget, initial, seed, &told) {
                        Some(r) => theirs.push(r),
                        None => {
                            println!("bo_skopt: skipped (pip install scikit-optimize)");
                            return;
                        }
                    }
                }
            }
            let mean_at = |runs: &[BoRun], n: usize| {
                let m = runs.iter().map(|r| r.trace[n - 1]).sum::<f64>() / runs.len() as f64;
                if *geometric {
                    m.exp()
                } else {
                    m
                }
            };
            let per_iter = |runs: &[BoRun]| {
                runs.iter().map(|r| r.secs).sum::<f64>() / (runs.len() * budget) as f64
            };
            let checkpoints: Vec<usize> = (1..=budget / 10).map(|k| 10 * k).collect();
            let fmt = |runs: &[BoRun]| {
                checkpoints
                    .iter()
                    .map(|&n| format!("{n}: {:.4}", mean_at(runs, n)))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            println!(
                "bo_pam: {name} ({design}), budget {budget}, {nseeds} seeds: mean best after [{}]; {:.4} s per iteration",
                fmt(&ours),
                per_iter(&ours)
            );
            if theirs.is_empty() {
                // Per seed, to pair with skopt's traces of another run (skopt is seeded).
                for (k, a) in ours.iter().enumerate() {
                    let at: Vec<String> = checkpoints
                        .iter()
                        .map(|&n| format!("{:.6}", a.trace[n - 1]))
                        .collect();
                    println!(
                        "bo_seed_pam: {name} | {design} | {} | {}",
                        first_seed + k as u64,
                        at.join(" ")
                    );
                }
                continue;
            }
            let wins: Vec<String> = checkpoints
                .iter()
                .map(|&n| {
                    let k = ours
                        .iter()
                        .zip(&theirs)
                        .filter(|(a, b)| a.trace[n - 1] <= b.trace[n - 1])
                        .count();
                    format!("{n}: {k}")
                })
                .collect();
            let ratio = per_iter(&theirs) / per_iter(&ours);
            println!(
                "bo_skopt: {name} ({design}), budget {budget}, {nseeds} seeds: mean best after [{}]; {:.4} s per iteration; pam is {ratio:.1}x faster per iteration; seeds where pam is at least as good [{}]",
                fmt(&theirs),
                per_iter(&theirs),
                wins.join(", ")
            );
            // Paired difference pam - skopt over the seeds: mean and standard error.
            let paired = |n: usize| {
                let d: Vec<f64> = ours
                    .iter()
                    .zip(&theirs)
                    .map(|(a, b)| a.trace[n - 1] - b.trace[n - 1])
                    .collect();
                let k = d.len() as f64;
                let m = d.iter().sum::<f64>() / k;
                let v = d.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (k - 1.0).max(1.0);
                (m, (v / k).sqrt())
            };
            // Per seed, for combining runs over disjoint seed ranges.
            for (k, (a, b)) in ours.iter().zip(&theirs).enumerate() {
                let at: Vec<String> = checkpoints
                    .iter()
                    .map(|&n| format!("{:.6}/{:.6}", a.trace[n - 1], b.trace[n - 1]))
                    .collect();
                println!(
                    "bo_seed: {name} | {design} | {} | {}",
                    first_seed + k as u64,
                    at.join(" ")
                );
            }
            for &n in &checkpoints {
                let (dm, dse) = paired(n);
                table.push(format!(
                    "bo_table: {name} | {design} | {n} | {:.4} | {:.4} | {dm:+.3} ± {dse:.3} | {} of {nseeds} | {ratio:.1}x",
                    mean_at(&ours, n),
                    mean_at(&theirs, n),
                    ours.iter()
                        .zip(&theirs)
                        .filter(|(a, b)| a.trace[n - 1] <= b.trace[n - 1])
                        .count()
                ));
            }
        }
    }
    if !table.is_empty() {
        println!(
            "bo_table: objective | design | evaluations | pam mean best | skopt mean best | \
             paired pam - skopt (± s.e.) | seeds pam <= skopt | optimiser time ratio"
        );
        for r in table {
            println!("{r}");
        }
    }
}

/// One VRC control step (the solve of Eq. 3.19 for all four joints, issue 15's real-time
/// requirement: at most 1 ms on one core with a 300-point model; the robot's budget is
/// 10 ms): an s4 model of 300 k-means points from 60 s of PID tracking of the 0.1 Hz sine
/// on the ideal arm (where VRC tracks: on the realistic arm it leaves the data and its
/// solves end at the bounds at once), then 3000 closed-loop steps on the sine, each
/// `Vrc::step_ahead` timed alone (the plant's step excluded). Prints the median, 99th
/// percentile and largest step time and the mean solver iterations and cost evaluations
/// per joint. `PAM_VRC_BENCH_HORIZON=H` times the H-step controller (default 1).
fn bench_vrc() {
    use pam::control::vrc::{Vrc, VrcOptions};
    use pam::control::Reference;
    use pam::model::dynamics::{DynamicsModel, FitSpec};
    let cfg = PlantConfig::preset("ideal").expect("preset");
    let reference = Reference::named("sine0.1").expect("sine0.1");
    let table = pam::control::record_tracking(&cfg, "sine0.1", 6000, 1);
    let spec = FitSpec {
        features: pam::data::features::FeatureSpec::parse("s4").expect("s4"),
        target_suffix: String::new(),
        joints: vec![0, 1, 2, 3],
        selection: pam::data::subsample::Selection::Kmeans,
        points: 300,
        seed: 1,
        gp: FitOptions::default(),
    };
    let model = DynamicsModel::fit(&table, &spec).expect("fit");
    let mut arm = SimArm::new(&cfg, 2);
    let dt = arm.control_period();
    let horizon: usize = std::env::var("PAM_VRC_BENCH_HORIZON")
        .ok()
        .map(|v| v.parse().expect("PAM_VRC_BENCH_HORIZON: a number of steps"))
        .unwrap_or(1);
    let opts = VrcOptions {
        horizon,
        ..VrcOptions::default()
    };
    let mut vrc = Vrc::new(model, arm.pressure_range(), dt, opts).expect("controller");
    let steps = 3000;
    let mut timed = Vec::with_capacity(steps);
    let mut cpu = Vec::with_capacity(steps);
    let (mut iterations, mut evaluations) = (0usize, 0usize);
    for _ in 0..steps {
        let obs = arm.observe().clone();
        let refs: Vec<[f64; 4]> = (1..=horizon)
            .map(|k| reference.at(obs.t + k as f64 * dt).q)
            .collect();
        let c0 = thread_cpu_seconds();
        let t0 = Instant::now();
        let out = vrc.step_ahead(&obs, &refs);
        let wall = t0.elapsed().as_secs_f64();
        cpu.push(thread_cpu_seconds() - c0);
        let its: usize = out.iterations.iter().sum();
        let evals: usize = out.evaluations.iter().sum();
        timed.push((wall, its, evals));
        iterations += its;
        evaluations += evals;
        let applied = arm.step(&out.p_des);
        vrc.applied(&applied);
    }
    timed.sort_by(|a, b| a.0.total_cmp(&b.0));
    let times: Vec<f64> = timed.iter().map(|t| t.0).collect();
    // Whether the slowest steps are the ones whose solves iterate longest (the work) or
    // ordinary ones (the machine's other load).
    let tail = &timed[steps - steps / 100..];
    let per_joint = |v: usize, steps: usize| v as f64 / (4 * steps) as f64;
    let tail_iterations = per_joint(tail.iter().map(|t| t.1).sum(), tail.len());
    let tail_evaluations = per_joint(tail.iter().map(|t| t.2).sum(), tail.len());
    cpu.sort_by(f64::total_cmp);
    let at = |v: &[f64], q: f64| v[((q * (steps - 1) as f64).round() as usize).min(steps - 1)];
    println!(
        "vrc: one control step, 300-point s4 model of the ideal arm, 4 joints, horizon {horizon}, {steps} steps: wall time median {:.3} ms, \
         99th percentile {:.3} ms, largest {:.3} ms; thread CPU time median {:.3} ms, 99th percentile {:.3} ms, \
         largest {:.3} ms; per joint {:.1} solver iterations and {:.1} cost evaluations, {:.1} and {:.1} in the \
         slowest 1 % of steps",
        1e3 * at(&times, 0.5),
        1e3 * at(&times, 0.99),
        1e3 * times[steps - 1],
        1e3 * at(&cpu, 0.5),
        1e3 * at(&cpu, 0.99),
        1e3 * cpu[steps - 1],
        per_joint(iterations, steps),
        per_joint(evaluations, steps),
        tail_iterations,
        tail_evaluations
    );
}

/// CPU time of the calling thread (s): the work of a step without the time the scheduler
/// gave to other processes while it ran.
fn thread_cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid timespec for the call to fill.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
}

/// How good the best of a 10-point initial design is on the joint-tuning objective of
/// `bench_bo`, over seeds 0..S (`PAM_BO_BENCH_SEEDS`, default 60): pam's Latin hypercube
/// (the first 10 points `bo::Optimizer` asks for) against 10 uniform points (the kind of
/// design skopt draws), geometric mean of the loss. Tells whether a gap at 10 evaluations
/// between two optimisers is their designs' kind or the seeds' luck.
fn bench_bo_design() {
    let nseeds: u64 = std::env::var("PAM_BO_BENCH_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let f = joint_tuning_objective();
    let (lo, hi): (Vec<f64>, Vec<f64>) = pam::tune::DEFAULT_BOUNDS.iter().copied().unzip();
    let (mut lhs, mut uniform) = (Vec::new(), Vec::new());
    for seed in 0..nseeds {
        let space = pam::bo::Space::new(lo.clone(), hi.clone()).expect("box");
        let opts = pam::bo::BoOptions {
            initial: 10,
            seed,
            ..Default::default()
        };
        let mut opt = pam::bo::Optimizer::new(space, opts).expect("options");
        let mut best = f64::INFINITY;
        for _ in 0..10 {
            let x = opt.ask();
            let y = f(&x);
            best = best.min(y);
            opt.tell(x, y).expect("tell");
        }
        lhs.push(best);
        let design = shared_design(&f, &lo, &hi, 10, 5000 + seed);
        uniform.push(design.iter().map(|(_, y)| *y).fold(f64::INFINITY, f64::min));
    }
    let stats = |v: &[f64]| {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
        (m, sd / n.sqrt())
    };
    let ((ml, sl), (mu, su)) = (stats(&lhs), stats(&uniform));
    println!(
        "bo_design: joint tuning, best of 10, {nseeds} seeds: pam's Latin hypercube {:.4} \
         (log {ml:.3} ± {sl:.3}), uniform {:.4} (log {mu:.3} ± {su:.3})",
        ml.exp(),
        mu.exp()
    );
}

/// A recording of `secs` at 100 Hz from the ideal arm drawn anew (`--perturb-arm 0.3
/// --arm-seed 3`) with its sensors and braid hysteresis.
fn perturbed_recording(secs: f64, seed: u64) -> pam::data::Table {
    let mut cfg = PlantConfig::preset("ideal")
        .unwrap()
        .perturbed(0.3, 3)
        .unwrap();
    for e in ["quantization", "pressure_noise", "hysteresis"] {
        cfg.set_enabled(e, true).unwrap();
    }
    let mut arm = SimArm::new(&cfg, seed);
    let mut driver = Driver::OpenLoop(Excitation::new(
        pam::control::excite::Kind::Random,
        secs,
        seed,
    ));
    let mut t = run(&mut arm, &mut driver, (secs * 100.0) as usize, |_| {});
    t.push_provenance("bench");
    t
}

fn bench_diagnosis() {
    use pam::diagnose::refit::refit_check;
    use pam::model::physics::{
        calibrate_starts, default_free, CalibrateOptions, PhysicsModel, Prepared,
    };
    let start_cfg = pam::model::physics::model_config(&PlantConfig::preset("ideal").unwrap());
    let opts = CalibrateOptions::default();
    // `pam calibrate`'s default: three starts (the first two stages from each).
    let fit = |t: &pam::data::Table, starts: usize| {
        let data = Prepared::from_table(t, 10.0).unwrap();
        let mut free = default_free(&start_cfg);
        let t0 = Instant::now();
        let (cfg, rep) = calibrate_starts(
            &start_cfg,
            &data,
            &mut free,
            &opts,
            starts,
            0,
            true,
            |_, _, _| {},
        )
        .unwrap();
        let s = t0.elapsed().as_secs_f64();
        let mut m = PhysicsModel::new(&cfg, free, 10.0, opts.horizon);
        m.fit = Some(rep);
        (m, s)
    };
    let long = perturbed_recording(120.0, 1);
    for starts in [1, pam::model::physics::DEFAULT_STARTS] {
        let (m, s) = fit(&long, starts);
        println!(
            "calibrate_default: {} rows at 100 Hz, {} free parameters, staged, {starts} start(s), in {s:.1} s (target <= 60 s); 25-step NRMSE {:.2e}",
            long.nrows(),
            m.free.len(),
            m.fit.as_ref().unwrap().nrmse_horizon.iter().sum::<f64>() / 4.0
        );
    }
    let train = perturbed_recording(60.0, 1);
    let test = perturbed_recording(30.0, 101);
    let (m, s_cal) = fit(&train, pam::model::physics::DEFAULT_STARTS);
    let cands = pam::diagnose::refit::missing(&m);
    let t0 = Instant::now();
    let model = pam::diagnose::Model::Physics(m.clone());
    let screen = pam::diagnose::diagnose(
        &model,
        &test,
        &pam::diagnose::Options::default(),
        None,
        "m.json",
    )
    .unwrap();
    assert!(screen.rows > 0);
    let r = refit_check(
        &m,
        &train,
        Some(&test),
        &cands,
        0.01,
        0.05,
        &opts,
        &mut |_, _, _| {},
    )
    .unwrap();
    let s = t0.elapsed().as_secs_f64();
    println!(
        "diagnose_refit: the screen and {} candidates refitted (60 s train, 30 s test, {} base fits) in {s:.1} s \
         (target <= 120 s), after a {s_cal:.1} s calibration; flagged {:?}",
        cands.len(),
        r.base_fits,
        r.significant().map(|c| c.effect.as_str()).collect::<Vec<_>>()
    );
}

/// Issue 14: `pam fit-gp` on pipeline data against scikit-learn on the very matrices of its
/// model files. 120 s of the realistic arm (`--excite mixed --seed 3`), filtered with
/// `--suffix _f`, then for each state composition and N `pam fit-gp --kernel se --restarts 2
/// --seed 1 --target-suffix _f --select kmeans` (its wall time: selection and four fits) and
/// sklearn's four fits of the same inputs and targets (`benches/gp_pipeline_sklearn.py`).
/// Runs only when named (`cargo bench --bench speed -- gp-pipeline`): at N = 1000 sklearn
/// takes minutes per joint. `PAM_GP_PIPELINE_N` (default 200,500,1000) and
/// `PAM_GP_PIPELINE_FEATURES` (default s1,s4,s5) pick the cells.
fn bench_gp_pipeline() {
    let pam = env!("CARGO_BIN_EXE_pam");
    let list = |var: &str, default: &str| -> Vec<String> {
        std::env::var(var)
            .unwrap_or_else(|_| default.into())
            .split(',')
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
            .collect()
    };
    let sizes = list("PAM_GP_PIPELINE_N", "200,500,1000");
    let features = list("PAM_GP_PIPELINE_FEATURES", "s1,s4,s5");
    let dir = std::env::temp_dir().join(format!("pam-gp-pipeline-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |args: &[&str]| {
        let o = std::process::Command::new(pam)
            .args(args)
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "pam {args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    run(&[
        "record",
        "--preset",
        "realistic",
        "--excite",
        "mixed",
        "--duration",
        "120",
        "--seed",
        "3",
        "-q",
        "-o",
        "r.parquet",
    ]);
    run(&[
        "filter",
        "r.parquet",
        "--suffix",
        "_f",
        "-q",
        "-o",
        "f.parquet",
    ]);
    let mut cells = Vec::new();
    for f in &features {
        for n in &sizes {
            let model = format!("{f}-{n}.json");
            let t0 = Instant::now();
            run(&[
                "fit-gp",
                "f.parquet",
                "--features",
                f,
                "--select",
                "kmeans",
                "-n",
                n,
                "--kernel",
                "se",
                "--restarts",
                "2",
                "--seed",
                "1",
                "--target-suffix",
                "_f",
                "-q",
                "-o",
                &model,
            ]);
            cells.push((f.clone(), n.clone(), model, t0.elapsed().as_secs_f64()));
        }
    }
    let have_sklearn = std::process::Command::new("python3")
        .args(["-c", "import sklearn"])
        .output()
        .is_ok_and(|o| o.status.success());
    println!(
        "gp_pipeline: state | N | d | joint | pam LML | sklearn LML | pam - sklearn | pam fit s | sklearn fit s | ratio | pam starts | sklearn starts"
    );
    let (mut pam_total, mut sk_total) = (0.0, 0.0);
    let mut behind = Vec::new();
    for (f, n, model, cmd_s) in &cells {
        let path = dir.join(model);
        let text = std::fs::read_to_string(&path).unwrap();
        // sklearn on the file's matrices, one line per joint.
        let sk: Vec<(f64, f64, String)> = if have_sklearn {
            let script = concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/benches/gp_pipeline_sklearn.py"
            );
            let o = std::process::Command::new("python3")
                .args([script, "2", path.to_str().unwrap()])
                .output()
                .unwrap();
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .filter(|l| l.starts_with("sklearn_pipeline"))
                .map(|l| {
                    let w: Vec<&str> = l.split_whitespace().collect();
                    let at = |k: &str| w[w.iter().position(|x| *x == k).unwrap() + 1];
                    let num = |k: &str| at(k).parse::<f64>().unwrap();
                    (num("lml"), num("fit_seconds"), at("starts").to_string())
                })
                .collect()
        } else {
            Vec::new()
        };
        let dm = pam::model::dynamics::DynamicsModel::from_json(&text).unwrap();
        let spec = dm.fit_spec(dm.spec());
        for (j, jm) in dm.joints.iter().enumerate() {
            // pam's fit of the same matrices in this process, with the options the model
            // file records: the same LML bit for bit, timed alone.
            let file = &jm.gp;
            let opts = spec.gp_options(jm.joint);
            let t0 = Instant::now();
            let g = Gp::fit(&file.x, file.n, file.d, &file.y, &opts).unwrap();
            let pam_s = t0.elapsed().as_secs_f64();
            assert_eq!(
                g.lml.to_bits(),
                file.lml.to_bits(),
                "{model} joint {j}: the refit is not the file's fit"
            );
            let starts: Vec<String> = g.starts.iter().map(|s| format!("{:.2}", s.lml)).collect();
            match sk.get(j) {
                Some((sl, sk_s, sk_starts)) => {
                    pam_total += pam_s;
                    sk_total += sk_s;
                    if g.lml < sl - 1e-2 {
                        behind.push(format!("{f} N={n} joint {j}: {:.3}", g.lml - sl));
                    }
                    println!(
                        "gp_pipeline: {f} | {n} | {} | {j} | {:.3} | {sl:.3} | {:+.3} | {pam_s:.3} | {sk_s:.2} | {:.1}x | {} | {sk_starts}",
                        g.d,
                        g.lml,
                        g.lml - sl,
                        sk_s / pam_s,
                        starts.join(",")
                    )
                }
                None => println!(
                    "gp_pipeline: {f} | {n} | {} | {j} | {:.3} | - | - | {pam_s:.3} | - | - | {} | - \
                     (pip install scikit-learn to compare)",
                    g.d,
                    g.lml,
                    starts.join(",")
                ),
            }
        }
        println!("gp_pipeline: {f} N={n}: `pam fit-gp` took {cmd_s:.2} s (reading, k-means selection, 4 fits, writing)");
    }
    if sk_total > 0.0 {
        println!(
            "gp_pipeline: all cells: pam {pam_total:.1} s, sklearn {sk_total:.1} s of fitting ({:.1}x); pam behind sklearn by more than 0.01: {}",
            sk_total / pam_total,
            if behind.is_empty() { "nowhere".to_string() } else { behind.join("; ") }
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The 20 real flights shipped in datasets/ball-flights.
fn shipped_flights() -> Vec<pam::world::flights::RecordedFlight> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/ball-flights");
    pam::world::flights::read_flight_dir(&dir)
        .expect("datasets/ball-flights")
        .into_iter()
        .map(|(_, f)| f)
        .collect()
}

/// The table-tennis episode of Algorithm 2 (issue 16's speed requirement: well under 1 ms
/// of wall time per 10 ms step, 1.5 million steps under 30 s on one core): episodes on the
/// 20 shipped real flights with the realistic plant and random pressure changes (seeded),
/// 200 000 steps in all, the plant's own step included. Prints the time per step and the
/// time 1.5 million steps take at that rate.
fn bench_episode() {
    use pam::world::episode::{Episode, EpisodeConfig, Task};
    let flights = shipped_flights();
    let cfg = EpisodeConfig::recorded(Task::Return);
    let plant_cfg = PlantConfig::preset("realistic").unwrap();
    let total = 200_000;
    let times: Vec<(f64, usize, usize)> = (0..3)
        .map(|_| {
            let mut rng = pam::rng::Rng::new(5);
            let (mut steps, mut episodes, mut hits) = (0, 0, 0);
            let start = Instant::now();
            while steps < total {
                let arm = SimArm::new(&plant_cfg, episodes as u64);
                let mut ep = Episode::new(&cfg, arm, &flights, &mut rng);
                loop {
                    let action: [f64; 8] = std::array::from_fn(|_| 0.3 * rng.normal());
                    let out = ep.step(&action);
                    steps += 1;
                    if out.done.is_some() {
                        break;
                    }
                }
                hits += usize::from(ep.hit().is_some());
                episodes += 1;
            }
            (start.elapsed().as_secs_f64() / steps as f64, episodes, hits)
        })
        .collect();
    let per_step = median(times.iter().map(|t| t.0).collect());
    let (_, episodes, hits) = times[0];
    println!(
        "episode: {total} steps of Algorithm 2 (realistic plant, 20 real flights, random actions; {episodes} episodes, {hits} hits): \
         {:.1} us per 10 ms step ({:.0}x real time); 1.5 million steps in {:.1} s",
        1e6 * per_step,
        0.01 / per_step,
        1.5e6 * per_step
    );
}

/// The flight model fitted to the 20 shipped real flights (issue 16, item 2; the tests in
/// `world::fit` assert these figures' bounds): the drag coefficient with its standard error,
/// without and with a fitted spin, the fitted paths' RMS and largest distance, the
/// prediction of every other flight from its first 100 ms with the drag of the rest, and the
/// table's restitution from the bounces. Not a timing: the fits take milliseconds.
fn bench_flights() {
    use pam::world::ball::{Flight, Table, GRAVITY};
    use pam::world::fit::{fit_flights, fit_table_bounce, predict_flight};
    let flights = shipped_flights();
    for lift in [false, true] {
        let fit = fit_flights(&flights, lift).expect("fits");
        let (cd, se) = fit.drag_coefficient();
        let rms: Vec<f64> = fit.flights.iter().map(|f| f.rms).collect();
        let max: Vec<f64> = fit.flights.iter().map(|f| f.max).collect();
        let range = |v: &[f64]| {
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(0.0, f64::max);
            format!("{:.1}-{:.1} cm", 100.0 * lo, 100.0 * hi)
        };
        let k: Vec<f64> = fit.flights.iter().map(|f| f.drag).collect();
        let cx: Vec<f64> = fit.flights.iter().map(|f| f.lift[0]).collect();
        let span = |v: &[f64]| {
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            format!("{lo:.3}-{hi:.3} /m")
        };
        println!(
            "flights: {} real flights, {}: drag coefficient {cd:.3} +- {se:.3} (k {}{}); fitted paths to the bounce {} RMS, {} at most",
            fit.flights.len(),
            if lift { "drag and a fitted spin per flight" } else { "drag only (no spin)" },
            span(&k),
            if lift { format!(", spin c_x {}", span(&cx)) } else { String::new() },
            range(&rms),
            range(&max)
        );
    }
    let half: Vec<_> = flights.iter().step_by(2).cloned().collect();
    let drag = fit_flights(&half, false).expect("fits").drag;
    let flight = Flight {
        gravity: GRAVITY,
        drag,
        lift: [0.0; 3],
    };
    let errs: Vec<f64> = flights
        .iter()
        .skip(1)
        .step_by(2)
        .filter_map(|f| predict_flight(f, &flight, 10))
        .collect();
    let no_drag = Flight {
        drag: 0.0,
        ..flight
    };
    let errs0: Vec<f64> = flights
        .iter()
        .skip(1)
        .step_by(2)
        .filter_map(|f| predict_flight(f, &no_drag, 10))
        .collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    println!(
        "flights: {} of the other 10 predicted from their first 100 ms with the drag of 10 (a flight needs 20 samples before its bounce): largest distance to the bounce {:.1}-{:.1} cm (mean {:.1}); without drag mean {:.1} cm",
        errs.len(),
        100.0 * errs.iter().copied().fold(f64::INFINITY, f64::min),
        100.0 * errs.iter().copied().fold(0.0, f64::max),
        100.0 * mean(&errs),
        100.0 * mean(&errs0)
    );
    let b = fit_table_bounce(&flights, &Table::recorded()).expect("bounces");
    println!(
        "flights: {} first bounces: normal restitution {:.3} +- {:.3}, tangential factor {:.3} +- {:.3}; outgoing velocity predicted within {:.2} m/s RMS",
        b.bounces.len(),
        b.restitution.0,
        b.restitution.1,
        b.tangential.0,
        b.tangential.1,
        b.rms_error
    );
}

/// PPO with Table 4.1's settings (1 x 512 tanh networks, 4096 steps per update, 8
/// minibatches, 32 epochs) on a free environment of 36 observations and 8 actions: one
/// update's wall time (`PAM_PPO_BENCH_UPDATES`, default 2, after one untimed), in f32 and
/// f64, on one thread and with the two networks side by side on two, the steps per second and
/// the time 1.5 million steps would take; then stable-baselines3 on the same environment and
/// settings, and the ratio.
fn bench_ppo() {
    use pam::rl::envs::FreeStep;
    use pam::rl::train::{Ppo, PpoConfig};
    let updates: usize = std::env::var("PAM_PPO_BENCH_UPDATES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2);
    let cores = pam::par::cores();
    fn time<T: pam::rl::net::Real>(par: faer::Par, updates: usize) -> f64 {
        let mut env = FreeStep::new(36, 8);
        let cfg = PpoConfig::default();
        let steps = cfg.nsteps;
        let mut ppo: Ppo<T> = Ppo::new(&env, cfg, 366, 1);
        ppo.par = par;
        ppo.update(&mut env).expect("finite");
        let start = Instant::now();
        for _ in 0..updates {
            ppo.update(&mut env).expect("finite");
        }
        start.elapsed().as_secs_f64() / (updates * steps) as f64
    }
    let mut ours = 0.0;
    for (name, par) in [
        ("1 thread", faer::Par::Seq),
        ("all cores", faer::Par::rayon(cores)),
    ] {
        for (ty, per_step) in [
            ("f32", time::<f32>(par, updates)),
            ("f64", time::<f64>(par, updates)),
        ] {
            println!(
                "ppo: Table 4.1 on a free 36/8 environment, {ty}, {name} ({cores} cores): {:.0} steps/s including updates; 1.5 million steps in {:.1} min",
                1.0 / per_step,
                1.5e6 * per_step / 60.0
            );
            if ty == "f32" && name == "all cores" {
                ours = 1.0 / per_step;
            }
        }
    }
    // stable-baselines3 on the same environment and settings (benches/ppo_sb3.py), with
    // the interpreter of PAM_SB3_PYTHON (default python3) when it has SB3.
    let python = std::env::var("PAM_SB3_PYTHON").unwrap_or_else(|_| "python3".into());
    let have = std::process::Command::new(&python)
        .args(["-c", "import stable_baselines3, gymnasium"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !have {
        println!("ppo_sb3: skipped (PAM_SB3_PYTHON=a python with stable-baselines3 and gymnasium)");
        return;
    }
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/ppo_sb3.py");
    let out = std::process::Command::new(&python)
        .arg(script)
        .args(["speed", &updates.to_string(), &cores.to_string()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let Some(sb3) = text
        .lines()
        .find_map(|l| l.strip_prefix("steps_per_s "))
        .and_then(|v| v.trim().parse::<f64>().ok())
    else {
        println!(
            "ppo_sb3: failed: {}",
            String::from_utf8_lossy(&out.stderr)
                .lines()
                .last()
                .unwrap_or("")
        );
        return;
    };
    println!(
        "ppo_sb3: stable-baselines3, Table 4.1 on the same free 36/8 environment, torch on {cores} threads: {sb3:.0} steps/s including updates; 1.5 million steps in {:.1} min; pam (f32, {cores} cores) is {:.2}x its speed",
        1.5e6 / sb3 / 60.0,
        ours / sb3
    );
}

fn main() {
    // `cargo bench` passes --bench; `cargo test` runs benches only with --benches.
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let only: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let want = |name: &str| only.is_empty() || only.iter().any(|o| name.contains(o.as_str()));
    if want("plant") {
        bench_plant();
    }
    if want("kmeans") {
        bench_kmeans();
    }
    if want("gp") {
        bench_gp();
    }
    if want("bo") {
        bench_bo();
    }
    if want("diagnosis") {
        bench_diagnosis();
    }
    if want("vrc") {
        bench_vrc();
    }
    if want("episode") {
        bench_episode();
    }
    if want("flights") {
        bench_flights();
    }
    if want("ppo") {
        bench_ppo();
    }
    // Only when named: is a 10-point design luck (no reference library needed)?
    if only.iter().any(|o| o == "bo-design") {
        bench_bo_design();
    }
    // Long (sklearn at N = 1000): only when named.
    if only.iter().any(|o| o == "gp-pipeline") {
        bench_gp_pipeline();
    }
}
