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

use std::time::Instant;

use pam::control::{run, Driver, Excitation};
use pam::data::subsample::{benchmark_data, kmeans};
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
    let exc = Excitation::new("random", steps as f64 * 0.01, 0).unwrap();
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
            let mut driver =
                Driver::OpenLoop(Excitation::new("random", steps as f64 * 0.01, 0).unwrap());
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

/// pam's BO against scikit-optimize's gp_minimize (EI), same budget and initial points,
/// seeds 0..5: the mean best value after 10, 20, ... evaluations and the optimiser's own
/// seconds per iteration.
fn bench_bo() {
    use pam::bo::{minimize, BoOptions, Space};
    let seeds: Vec<u64> = (0..5).collect();
    type Case = (&'static str, fn(&[f64]) -> f64, Vec<f64>, Vec<f64>, usize);
    let cases: Vec<Case> = vec![
        ("branin", branin, vec![-5.0, 0.0], vec![10.0, 15.0], 40),
        ("hartmann6", hartmann6, vec![0.0; 6], vec![1.0; 6], 60),
    ];
    let initial = 10;
    let checkpoints = |budget: usize| (1..=budget / 10).map(|k| 10 * k).collect::<Vec<_>>();
    let mean_at = |traces: &[Vec<f64>], n: usize| {
        traces.iter().map(|t| t[n - 1]).sum::<f64>() / traces.len() as f64
    };
    for (name, f, lo, hi, budget) in &cases {
        let mut traces = Vec::new();
        let t0 = Instant::now();
        for &seed in &seeds {
            let space = Space::new(lo.clone(), hi.clone()).expect("box");
            let opts = BoOptions {
                initial,
                seed,
                ..BoOptions::default()
            };
            let r = minimize(f, space, *budget, opts).expect("bo");
            let mut best = f64::INFINITY;
            traces.push(
                r.history
                    .iter()
                    .map(|(_, y)| {
                        best = best.min(*y);
                        best
                    })
                    .collect::<Vec<f64>>(),
            );
        }
        let per_iter = t0.elapsed().as_secs_f64() / (seeds.len() * budget) as f64;
        let at: Vec<String> = checkpoints(*budget)
            .iter()
            .map(|&n| format!("{n}: {:.4}", mean_at(&traces, n)))
            .collect();
        println!(
            "bo_pam: {name}, budget {budget}, {} seeds: mean best after [{}]; {:.4} s per iteration",
            seeds.len(),
            at.join(", "),
            per_iter
        );
        if std::env::var_os("PAM_BENCH_NO_REFERENCE").is_some() {
            println!("bo_skopt: skipped (PAM_BENCH_NO_REFERENCE is set)");
            continue;
        }
        let script = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/bo_skopt.py");
        let out = std::process::Command::new("python3")
            .arg(script)
            .args([name.to_string(), budget.to_string(), initial.to_string()])
            .args(seeds.iter().map(|s| s.to_string()))
            .output();
        let Some(out) = out.ok().filter(|o| o.status.success()) else {
            println!("bo_skopt: skipped (pip install scikit-optimize)");
            continue;
        };
        let (mut st, mut secs) = (Vec::new(), 0.0);
        for line in String::from_utf8_lossy(&out.stdout).lines() {
            let w: Vec<&str> = line.split_whitespace().collect();
            if w.len() == 8 && w[0] == "skopt_bo" {
                secs += w[5].parse::<f64>().unwrap_or(f64::NAN);
                st.push(
                    w[7].split(',')
                        .map(|v| v.parse().unwrap_or(f64::NAN))
                        .collect::<Vec<f64>>(),
                );
            }
        }
        if st.len() != seeds.len() {
            println!(
                "bo_skopt: unexpected output: {}",
                String::from_utf8_lossy(&out.stdout)
            );
            continue;
        }
        let sper = secs / (seeds.len() * budget) as f64;
        let at: Vec<String> = checkpoints(*budget)
            .iter()
            .map(|&n| format!("{n}: {:.4}", mean_at(&st, n)))
            .collect();
        println!(
            "bo_skopt: {name}, budget {budget}, {} seeds: mean best after [{}]; {:.4} s per iteration; pam is {:.1}x faster per iteration",
            seeds.len(),
            at.join(", "),
            sper,
            sper / per_iter
        );
    }
}

/// The joint-tuning objective of `pam tune-bo` (joint 1 on the realistic arm, the other
/// joints hand-tuned, the hitting motion, log of the Eq. 2.18 loss), optimised by pam's BO
/// and by skopt's ask/tell Optimizer (driven from here over a pipe), same budget, initial
/// points and seeds.
fn bench_bo_tuning() {
    use pam::bo::{BoOptions, Optimizer, Space};
    use pam::tune::{track, Weights, DEFAULT_BOUNDS};
    use std::io::{BufRead, Write};
    let cfg = PlantConfig::preset("realistic").expect("preset");
    let reference = pam::control::Reference::named("hit").expect("hit");
    let hand = pam::control::pid::hand_tuned();
    let joint = 1;
    let objective = |x: &[f64]| {
        let mut g = hand;
        g[joint] = pam::control::JointGains::from_array(std::array::from_fn(|k| x[k]));
        track(&cfg, &g, &reference, 6.0, joint, 7)
            .weighted(&Weights::default())
            .max(1e-300)
            .ln()
    };
    let (budget, initial, seeds) = (60usize, 10usize, [0u64, 1, 2, 3, 4]);
    let (lo, hi): (Vec<f64>, Vec<f64>) = DEFAULT_BOUNDS.iter().copied().unzip();
    let trace_mean = |traces: &[Vec<f64>]| -> String {
        (1..=budget / 10)
            .map(|k| {
                let n = 10 * k;
                let m = traces.iter().map(|t| t[n - 1]).sum::<f64>() / traces.len() as f64;
                format!("{n}: {:.3}", m.exp())
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (mut pam_traces, mut pam_secs) = (Vec::new(), 0.0);
    for &seed in &seeds {
        let mut opt = Optimizer::new(
            Space::new(lo.clone(), hi.clone()).expect("box"),
            BoOptions {
                initial,
                seed,
                ..BoOptions::default()
            },
        )
        .expect("options");
        let mut best = f64::INFINITY;
        let mut trace = Vec::new();
        for _ in 0..budget {
            let t0 = Instant::now();
            let x = opt.ask();
            pam_secs += t0.elapsed().as_secs_f64();
            let y = objective(&x);
            let t0 = Instant::now();
            opt.tell(x, y).expect("tell");
            pam_secs += t0.elapsed().as_secs_f64();
            best = best.min(y);
            trace.push(best);
        }
        pam_traces.push(trace);
    }
    let pam_per = pam_secs / (seeds.len() * budget) as f64;
    println!(
        "bo_pam: joint-tuning (joint {joint}, 7 parameters), budget {budget}, {} seeds: mean best loss after [{}]; {pam_per:.4} s per iteration",
        seeds.len(),
        trace_mean(&pam_traces)
    );
    if std::env::var_os("PAM_BENCH_NO_REFERENCE").is_some() {
        println!("bo_skopt: skipped (PAM_BENCH_NO_REFERENCE is set)");
        return;
    }
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/benches/bo_skopt.py");
    let (mut sk_traces, mut sk_secs) = (Vec::new(), 0.0);
    for &seed in &seeds {
        let mut cmd = std::process::Command::new("python3");
        cmd.arg(script)
            .args([
                "asktell".to_string(),
                budget.to_string(),
                initial.to_string(),
                seed.to_string(),
            ])
            .args(lo.iter().zip(&hi).map(|(a, b)| format!("{a},{b}")))
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null());
        let Ok(mut child) = cmd.spawn() else {
            println!("bo_skopt: skipped (python3 missing)");
            return;
        };
        let mut stdin = child.stdin.take().expect("stdin");
        let mut lines = std::io::BufReader::new(child.stdout.take().expect("stdout")).lines();
        let mut best = f64::INFINITY;
        let mut trace = Vec::new();
        for _ in 0..budget {
            let Some(Ok(line)) = lines.next() else {
                println!("bo_skopt: skipped (pip install scikit-optimize)");
                return;
            };
            let x: Vec<f64> = line
                .split(',')
                .map(|v| v.trim().parse().unwrap_or(f64::NAN))
                .collect();
            let y = objective(&x);
            writeln!(stdin, "{y:?}").expect("pipe");
            best = best.min(y);
            trace.push(best);
        }
        if let Some(Ok(line)) = lines.next() {
            sk_secs += line
                .trim_start_matches("seconds ")
                .parse::<f64>()
                .unwrap_or(f64::NAN);
        }
        let _ = child.wait();
        sk_traces.push(trace);
    }
    let sk_per = sk_secs / (seeds.len() * budget) as f64;
    println!(
        "bo_skopt: joint-tuning (joint {joint}, 7 parameters), budget {budget}, {} seeds: mean best loss after [{}]; {sk_per:.4} s per iteration; pam is {:.1}x faster per iteration",
        seeds.len(),
        trace_mean(&sk_traces),
        sk_per / pam_per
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
        bench_bo_tuning();
    }
}
