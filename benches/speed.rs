//! `cargo bench`: the speed requirements of the foundation, measured side by side with the
//! reference a user would pick instead.
//!
//! - plant control steps per second on one core, realistic preset (target >= 200 000);
//! - k-means on 100 000 x 10 points, k = 100, one init, against scikit-learn's KMeans on the
//!   same data (target: no slower). sklearn runs when `python3 -c "import sklearn"` works.

use std::time::Instant;

use pam::control::{run, Driver, Excitation};
use pam::data::subsample::{benchmark_data, kmeans};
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
}
