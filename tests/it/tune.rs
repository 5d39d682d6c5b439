//! `pam tune-bo` through the binary: the trial log, the losses it stores, resuming a killed
//! run, same seed same bytes, the tuned gains, bad input.

use crate::common::Dir;

const SMALL: &[&str] = &["--preset", "ideal", "--joints", "1", "--initial", "4"];

fn tune(d: &Dir, out: &str, trials: usize, extra: &[&str]) -> crate::common::Run {
    let t = trials.to_string();
    let mut args = vec!["-q", "tune-bo", "-o", out, "--trials", &t];
    args.extend_from_slice(SMALL);
    args.extend_from_slice(extra);
    d.ok(&args)
}

/// The log as CSV (the trial columns, without the metadata).
fn csv(d: &Dir, log: &str) -> String {
    String::from_utf8(d.ok(&["convert", log, "--format", "csv"]).stdout).unwrap()
}

fn column(csv: &str, name: &str) -> Vec<String> {
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = head
        .iter()
        .position(|h| *h == name)
        .unwrap_or_else(|| panic!("no {name}"));
    lines
        .map(|l| l.split(',').nth(k).unwrap().to_string())
        .collect()
}

fn numbers(csv: &str, name: &str) -> Vec<f64> {
    column(csv, name)
        .iter()
        .map(|v| v.parse().unwrap())
        .collect()
}

#[test]
fn the_log_holds_every_trial_with_its_losses_and_the_best_gains() {
    let d = Dir::new();
    tune(
        &d,
        "t.parquet",
        16,
        &["--weights", "2,0.5,3", "--gains-out", "g.toml"],
    );
    let c = csv(&d, "t.parquet");
    assert_eq!(c.lines().count(), 17, "{c}");
    assert!(column(&c, "joint").iter().all(|j| j == "1"));
    let (lp, lv, la, loss) = (
        numbers(&c, "l_pos"),
        numbers(&c, "l_vel"),
        numbers(&c, "l_act"),
        numbers(&c, "loss"),
    );
    for i in 0..loss.len() {
        // Eq. 2.18 with the given weights.
        let w = 2.0 * lp[i] + 0.5 * lv[i] + 3.0 * la[i];
        assert!(
            (loss[i] - w).abs() <= 1e-12 * w.abs(),
            "row {i}: {} vs {w}",
            loss[i]
        );
    }
    let best = numbers(&c, "best_loss");
    for i in 1..best.len() {
        assert!(best[i] <= best[i - 1]);
        assert_eq!(
            best[i],
            loss[..=i].iter().cloned().fold(f64::INFINITY, f64::min)
        );
    }
    // The tuned gains are the best trial's, and pam record takes them.
    let g = std::fs::read_to_string(d.path("g.toml")).unwrap();
    let kp = numbers(&c, "kp");
    let ibest = (0..loss.len())
        .min_by(|&a, &b| loss[a].total_cmp(&loss[b]))
        .unwrap();
    assert!(g.contains(&format!("joint_1 = [{:?},", kp[ibest])), "{g}");
    d.ok(&[
        "-q",
        "record",
        "--preset",
        "ideal",
        "--excite",
        "pid:hit",
        "--gains",
        "g.toml",
        "-o",
        "r.parquet",
    ]);
}

#[test]
fn a_killed_run_resumes_to_the_same_trials_and_seeds_decide_the_bytes() {
    let d = Dir::new();
    tune(&d, "full.parquet", 12, &[]);
    tune(&d, "part.parquet", 7, &[]);
    // --resume with more trials continues the log exactly as the uninterrupted run went.
    tune(&d, "part.parquet", 12, &["--resume"]);
    assert_eq!(csv(&d, "part.parquet"), csv(&d, "full.parquet"));
    // Same seed, same bytes; another seed, other trials.
    let first = std::fs::read(d.path("full.parquet")).unwrap();
    tune(&d, "full.parquet", 12, &[]);
    assert_eq!(std::fs::read(d.path("full.parquet")).unwrap(), first);
    tune(&d, "other.parquet", 12, &["--seed", "9"]);
    assert_ne!(csv(&d, "other.parquet"), csv(&d, "full.parquet"));
}

#[test]
fn bad_bounds_references_and_logs_give_one_line_errors_and_leave_the_log_intact() {
    let d = Dir::new();
    let fails = |args: &[&str], needle: &str| {
        let before = d.files();
        let r = d.run(args);
        assert_eq!(r.code, 1, "{args:?}: {}", r.stderr);
        assert_eq!(r.stderr.lines().count(), 1, "{}", r.stderr);
        assert!(r.stderr.contains(needle), "`{needle}` in {}", r.stderr);
        assert_eq!(d.files(), before, "files changed by a failed run");
    };
    d.write("b.toml", b"kp = [3.0, 1.0]\n");
    fails(
        &["tune-bo", "-o", "t.parquet", "--bounds", "b.toml"],
        "b.toml: `kp`: the lower bound 3 is not below the upper bound 1",
    );
    d.write("u.toml", b"kz = [0.0, 1.0]\n");
    fails(
        &["tune-bo", "-o", "t.parquet", "--bounds", "u.toml"],
        "u.toml: unknown parameter `kz`",
    );
    d.write("ref.csv", b"t,x\n0,1\n0.01,2\n");
    fails(
        &["tune-bo", "-o", "t.parquet", "--reference", "ref.csv"],
        "ref.csv",
    );
    // A log to resume: a foreign Parquet file, a corrupt one, one of other settings.
    d.ok(&["-q", "record", "--duration", "1", "-o", "rec.parquet"]);
    fails(
        &["tune-bo", "-o", "rec.parquet", "--resume"],
        "rec.parquet: not a pam tune-bo trial log",
    );
    d.write("bad.parquet", b"PAR1 this is not parquet");
    fails(&["tune-bo", "-o", "bad.parquet", "--resume"], "bad.parquet");
    tune(&d, "t.parquet", 3, &[]);
    let log = std::fs::read(d.path("t.parquet")).unwrap();
    let mut args = vec![
        "tune-bo",
        "-o",
        "t.parquet",
        "--trials",
        "5",
        "--resume",
        "--seed",
        "4",
    ];
    args.extend_from_slice(SMALL);
    fails(&args, "t.parquet: made with another `seed` setting");
    assert_eq!(std::fs::read(d.path("t.parquet")).unwrap(), log);
}

/// Where each whitespace-separated word of a line ends (byte offsets).
fn token_ends(line: &str) -> Vec<usize> {
    let b = line.as_bytes();
    (0..b.len())
        .filter(|&i| b[i] != b' ' && (i + 1 == b.len() || b[i + 1] == b' '))
        .map(|i| i + 1)
        .collect()
}

/// Every data marker of every panel lies wholly inside that panel's frame (none clipped by
/// or drawn over it), in pixel space.
fn markers_inside_frames(svg: &str) {
    let num = |l: &str, a: &str| -> f64 {
        let k = l.find(&format!(" {a}=\"")).unwrap() + a.len() + 3;
        l[k..k + l[k..].find('"').unwrap()].parse().unwrap()
    };
    let mut n = 0;
    for group in svg.split("<g class=\"panel\">").skip(1) {
        let lines: Vec<&str> = group.lines().collect();
        let frame = lines
            .iter()
            .find(|l| l.contains("class=\"frame\""))
            .unwrap();
        let (x0, y0) = (num(frame, "x"), num(frame, "y"));
        let (x1, y1) = (x0 + num(frame, "width"), y0 + num(frame, "height"));
        for l in lines.iter().filter(|l| l.contains("class=\"marker")) {
            let (lo, hi) = if l.starts_with("<circle") {
                let (x, y, r) = (num(l, "cx"), num(l, "cy"), num(l, "r") + 0.2);
                ((x - r, y - r), (x + r, y + r))
            } else {
                let k = l.find("points=\"").unwrap() + 8;
                let pts: Vec<(f64, f64)> = l[k..k + l[k..].find('"').unwrap()]
                    .split(' ')
                    .map(|p| {
                        let (a, b) = p.split_once(',').unwrap();
                        (a.parse().unwrap(), b.parse().unwrap())
                    })
                    .collect();
                let w = num(l, "stroke-width") / 2.0;
                let min =
                    |f: fn(&(f64, f64)) -> f64| pts.iter().map(f).fold(f64::INFINITY, f64::min) - w;
                let max = |f: fn(&(f64, f64)) -> f64| {
                    pts.iter().map(f).fold(f64::NEG_INFINITY, f64::max) + w
                };
                ((min(|p| p.0), min(|p| p.1)), (max(|p| p.0), max(|p| p.1)))
            };
            assert!(
                lo.0 > x0 && lo.1 > y0 && hi.0 < x1 && hi.1 < y1,
                "{l} outside the frame {frame}"
            );
            n += 1;
        }
    }
    assert!(n > 0);
}

#[test]
fn pareto_lists_the_non_dominated_trials_and_plots_them() {
    let d = Dir::new();
    tune(&d, "t.parquet", 12, &[]);
    let c = csv(&d, "t.parquet");
    let (lp, lv) = (numbers(&c, "l_pos"), numbers(&c, "l_vel"));
    let r = d.ok(&["pareto", "t.parquet", "--format", "csv", "--plot", "f.svg"]);
    let out = String::from_utf8(r.stdout).unwrap();
    let front: Vec<usize> = column(&out, "iteration")
        .iter()
        .map(|v| v.parse().unwrap())
        .collect();
    // Eq. 2.19 checked by brute force over the log's own numbers.
    for i in 0..lp.len() {
        let dominated = (0..lp.len())
            .any(|j| lp[j] <= lp[i] && lv[j] <= lv[i] && (lp[j] < lp[i] || lv[j] < lv[i]));
        assert_eq!(front.contains(&i), !dominated, "trial {i}: {out}");
    }
    let svg = std::fs::read_to_string(d.path("f.svg")).unwrap();
    assert!(svg.contains("</svg>") && svg.contains("p0"));
    let j = d.ok(&["pareto", "t.parquet", "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&j.stdout).unwrap();
    let range = v[0]["p0_range"].as_array().unwrap();
    assert!(range[0].as_f64().unwrap() <= range[1].as_f64().unwrap());
    // The front's trials are outlined diamonds in their own p0 colour (on the colour map
    // over all of the joint's trials), the others circles: every trial is drawn once.
    let p0 = numbers(&c, "p0");
    let (lo, hi) = p0
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let fill = |l: &str| {
        let k = l.find(" fill=\"").unwrap() + 7;
        l[k..k + 7].to_string()
    };
    let diamonds: Vec<String> = svg
        .lines()
        .filter(|l| l.starts_with("<polygon class=\"marker"))
        .map(fill)
        .collect();
    let expected: Vec<String> = front
        .iter()
        .map(|&i| pam::report::svg::colormap((p0[i] - lo) / (hi - lo)))
        .collect();
    assert_eq!(diamonds, expected);
    let circles = svg
        .lines()
        .filter(|l| l.starts_with("<circle") && l.contains("class=\"marker"))
        .count();
    assert_eq!(circles + diamonds.len(), lp.len());
    markers_inside_frames(&svg);
    // The text table has column headers over aligned columns.
    let r = d.ok(&["pareto", "t.parquet"]);
    let text = String::from_utf8(r.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines[0].starts_with("joint 1: 12 trials"), "{text}");
    let head: Vec<&str> = lines[1].split_whitespace().collect();
    assert_eq!(
        head,
        ["trial", "l_pos", "l_vel", "p0", "unstable"],
        "{text}"
    );
    assert_eq!(lines.len(), 2 + front.len(), "{text}");
    for (row, &i) in lines[2..].iter().zip(&front) {
        let cells: Vec<&str> = row.split_whitespace().collect();
        assert_eq!(cells[0], i.to_string());
        assert_eq!(cells[1], format!("{:.4e}", lp[i]));
        assert_eq!(cells[4], "no");
        // Right-aligned under their headers: every cell ends where its header ends.
        assert_eq!(token_ends(row), token_ends(lines[1]), "{text}");
    }
    // The plot as PNG, twice the size of the SVG, the same bytes every time.
    let png = |name: &str| {
        d.ok(&["pareto", "t.parquet", "--plot", name, "-o", "out.txt"]);
        std::fs::read(d.path(name)).unwrap()
    };
    let a = png("f.png");
    assert!(a.starts_with(b"\x89PNG\r\n\x1a\n") && &a[12..16] == b"IHDR");
    assert_eq!(u32::from_be_bytes(a[16..20].try_into().unwrap()), 1800);
    assert_eq!(a, png("g.png"));
    // A file that is not a trial log is refused.
    d.ok(&["-q", "record", "--duration", "1", "-o", "rec.parquet"]);
    let r = d.run(&["pareto", "rec.parquet"]);
    assert_eq!(r.code, 1);
    assert!(
        r.stderr
            .contains("rec.parquet: not a pam tune-bo trial log"),
        "{}",
        r.stderr
    );
}

#[test]
fn a_run_killed_mid_way_resumes_from_its_log() {
    let d = Dir::new();
    tune(&d, "full.parquet", 40, &[]);
    // The same run, killed as soon as its log holds a few trials.
    let mut args = vec!["-q", "tune-bo", "-o", "killed.parquet", "--trials", "40"];
    args.extend_from_slice(SMALL);
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_pam"))
        .args(&args)
        .current_dir(d.path("."))
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while !d.path("killed.parquet").exists() && start.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let partial = csv(&d, "killed.parquet").lines().count() - 1;
    assert!(partial < 40, "the run finished before it was killed");
    tune(&d, "killed.parquet", 40, &["--resume"]);
    assert_eq!(
        csv(&d, "killed.parquet"),
        csv(&d, "full.parquet"),
        "resumed after {partial} trials"
    );
}
