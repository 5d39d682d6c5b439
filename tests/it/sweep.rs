//! `pam sweep` and `pam merge` (issue 18): a sweep over seeds of real recordings, run whole
//! and in shards (by --shard and by a Slurm array task's variables), merges to the same
//! bytes; a failing job and a missing shard are refused with one line and nothing written.

use crate::common::{pam_in, Dir};
use std::process::Command;

/// One job per seed: the last row of a 0.2 s recording of that seed (the job's stdout).
const JOB: &str = r#""$0" -q record --excite random --duration 0.2 --seed "$1" -o "r$1.csv" && tail -n 1 "r$1.csv""#;

fn sweep(d: &Dir, extra: &[&str], out: &str, env: &[(&str, &str)]) -> std::process::Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_pam"));
    c.current_dir(d.0.path())
        .args([
            "-q",
            "sweep",
            "seeds.txt",
            "--name",
            "demo",
            "--header",
            "t,row",
        ])
        .args(extra)
        .args(["-o", out, "--", "sh", "-c", JOB, env!("CARGO_BIN_EXE_pam")]);
    c.env_remove("SLURM_ARRAY_TASK_ID");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

#[test]
fn shards_merge_into_the_bytes_of_the_unsharded_run() {
    let d = Dir::new();
    d.write("seeds.txt", b"# seeds of the demo\n1\n2\n3\n\n4\n5\n6\n7\n");
    let o = sweep(&d, &["--jobs", "2"], "all.part", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let whole = d.ok(&["merge", "all.part", "-o", "whole.csv"]);
    assert!(
        whole.stderr.contains("7 jobs from 1 shard"),
        "{}",
        whole.stderr
    );
    let text = std::fs::read_to_string(d.path("whole.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 8, "{text}");
    assert_eq!(lines[0], "t,row");
    // Each row is its own seed's recording: seven different rows, in the list's order.
    for (k, l) in lines[1..].iter().enumerate() {
        let seed = (k + 1).to_string();
        let one = pam_in(
            d.0.path(),
            &[
                "-q",
                "record",
                "--excite",
                "random",
                "--duration",
                "0.2",
                "--seed",
                &seed,
                "--format",
                "csv",
            ],
            None,
        );
        let last = String::from_utf8(one.stdout).unwrap();
        assert_eq!(*l, last.lines().last().unwrap(), "seed {seed}");
    }
    let mut distinct = lines[1..].to_vec();
    distinct.sort();
    distinct.dedup();
    assert_eq!(distinct.len(), 7);

    // Three shards: two by --shard, the third as Slurm's array task 12 of 10..12.
    for i in 1..=2 {
        let o = sweep(
            &d,
            &["--shard", &format!("{i}/3")],
            &format!("p{i}.part"),
            &[],
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let slurm = [
        ("SLURM_ARRAY_TASK_ID", "12"),
        ("SLURM_ARRAY_TASK_MIN", "10"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
    ];
    let o = sweep(&d, &[], "p3.part", &slurm);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let p3 = std::fs::read_to_string(d.path("p3.part")).unwrap();
    assert!(
        p3.contains("#shard 3/3") && p3.contains("J 3 ") && p3.contains("J 6 "),
        "{p3}"
    );
    assert!(!p3.contains("J 1 ") && !p3.contains("J 4 "), "{p3}");
    d.ok(&[
        "merge",
        "p3.part",
        "p1.part",
        "p2.part",
        "-o",
        "sharded.csv",
        "--timings",
        "t.csv",
    ]);
    assert_eq!(
        std::fs::read(d.path("sharded.csv")).unwrap(),
        text.as_bytes()
    );
    let timings = std::fs::read_to_string(d.path("t.csv")).unwrap();
    assert_eq!(timings.lines().count(), 8, "{timings}");
    assert!(
        timings.lines().nth(3).unwrap().starts_with("3,\"3\","),
        "{timings}"
    );

    // A shard missing, or one part given twice: one line naming it, nothing written.
    for parts in [
        &["p1.part", "p2.part"][..],
        &["p1.part", "p2.part", "p2.part"][..],
    ] {
        let mut args = vec!["merge"];
        args.extend_from_slice(parts);
        args.extend_from_slice(&["-o", "bad.csv"]);
        let r = d.run(&args);
        assert_eq!(r.code, 1, "{}", r.stderr);
        assert_eq!(r.stderr.trim().lines().count(), 1, "{}", r.stderr);
        assert!(r.stderr.contains("shard"), "{}", r.stderr);
        assert!(!d.path("bad.csv").exists());
    }
    // A part of a sweep over another list does not merge.
    d.write("seeds.txt", b"1\n2\n3\n4\n5\n6\n8\n");
    let o = sweep(&d, &["--shard", "3/3"], "other.part", &[]);
    assert!(o.status.success());
    let r = d.run(&["merge", "p1.part", "p2.part", "other.part", "-o", "bad.csv"]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("other.part: a list of"), "{}", r.stderr);
    assert!(!d.path("bad.csv").exists());
}

#[test]
fn a_failing_job_stops_the_shard_with_nothing_written() {
    let d = Dir::new();
    // `--seed x` is refused by pam record: job 2 fails.
    d.write("seeds.txt", b"1\nx\n3\n");
    let o = sweep(&d, &[], "p.part", &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let last = err.lines().last().unwrap();
    assert!(last.contains("seeds.txt: job 2 (`x`) failed"), "{err}");
    assert!(last.contains("no part written"), "{err}");
    assert!(!d.path("p.part").exists());
    // A bad shard or array: one line, exit 1.
    d.write("seeds.txt", b"1\n2\n");
    let o = sweep(&d, &["--shard", "3/2"], "p.part", &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--shard: shard `3/2`"));
    let o = sweep(
        &d,
        &[],
        "p.part",
        &[
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
        ],
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("contiguous"));
    // Not a part: named.
    d.write("x.csv", b"a,b\n1,2\n");
    let r = d.run(&["merge", "x.csv"]);
    assert_eq!(r.code, 1);
    assert!(
        r.stderr.contains("x.csv: not a part of `pam sweep`"),
        "{}",
        r.stderr
    );
    assert!(!d.path("p.part").exists());
}
