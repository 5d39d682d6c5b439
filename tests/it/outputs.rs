//! Outputs never destroy anything: an output that is an input is refused before any work, a
//! FIFO or device is streamed into (never replaced), a symlink writes its target, a regular
//! file is replaced keeping its mode, a read-only one is refused. Everything happens inside
//! the test's temporary directory (devices are made there with mknod when running as root).

use std::os::unix::fs::{FileTypeExt, PermissionsExt};

use crate::common::Dir;

fn recorded(d: &Dir, name: &str) -> Vec<u8> {
    d.ok(&["-q", "record", "--duration", "1", "--seed", "3", "-o", name]);
    std::fs::read(d.path(name)).unwrap()
}

fn mode(d: &Dir, name: &str) -> u32 {
    std::fs::metadata(d.path(name))
        .unwrap()
        .permissions()
        .mode()
        & 0o777
}

#[test]
fn an_output_that_is_an_input_is_refused_before_any_work() {
    let d = Dir::new();
    let raw = recorded(&d, "same.parquet");
    std::fs::hard_link(d.path("same.parquet"), d.path("hard.parquet")).unwrap();
    std::os::unix::fs::symlink("same.parquet", d.path("link.parquet")).unwrap();
    for out in [
        "same.parquet",
        "./same.parquet",
        "hard.parquet",
        "link.parquet",
    ] {
        let r = d.run(&["filter", "same.parquet", "--cutoff", "5", "-o", out]);
        assert_eq!(r.code, 1, "-o {out}: {}", r.stderr);
        assert!(
            r.stderr.contains("refusing to overwrite an input"),
            "{}",
            r.stderr
        );
        assert_eq!(r.stderr.lines().count(), 1, "{}", r.stderr);
    }
    assert_eq!(std::fs::read(d.path("same.parquet")).unwrap(), raw);
    // Other commands and other inputs: the model of calibrate --model, diagnose's --train.
    d.ok(&[
        "-q",
        "record",
        "--preset",
        "ideal",
        "--excite",
        "random",
        "--duration",
        "4",
        "-o",
        "train.parquet",
    ]);
    std::fs::write(d.path("m.json"), "{}").unwrap();
    for args in [
        &[
            "calibrate",
            "train.parquet",
            "--model",
            "m.json",
            "-o",
            "m.json",
        ][..],
        &["convert", "train.parquet", "-o", "train.parquet"],
        &[
            "subsample",
            "train.parquet",
            "-n",
            "5",
            "-o",
            "train.parquet",
        ],
        &["fit-gp", "train.parquet", "-o", "train.parquet"],
        &[
            "diagnose",
            "train.parquet",
            "--model",
            "m.json",
            "-o",
            "r.txt",
            "--plot",
            "r.txt",
        ],
    ] {
        let r = d.run(args);
        assert_eq!(r.code, 1, "{args:?}: {}", r.stderr);
        assert!(
            r.stderr.contains("refusing to overwrite an input") || r.stderr.contains("two outputs"),
            "{args:?}: {}",
            r.stderr
        );
    }
    assert_eq!(std::fs::read(d.path("m.json")).unwrap(), b"{}");
    assert!(!d.path("r.txt").exists());
}

#[test]
fn fifos_and_devices_are_written_into_and_symlinks_write_their_target() {
    let d = Dir::new();
    recorded(&d, "a.parquet");
    // A FIFO: its reader gets the whole CSV, and it stays a FIFO.
    let fifo = d.path("out.fifo");
    assert!(std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let f = fifo.clone();
    let reader = std::thread::spawn(move || std::fs::read(f).unwrap());
    d.ok(&["convert", "a.parquet", "-o", "out.fifo", "--format", "csv"]);
    let got = String::from_utf8(reader.join().unwrap()).unwrap();
    assert_eq!(got.lines().filter(|l| !l.starts_with('#')).count(), 101);
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());

    // A character device (a null device made here; only root may make one).
    let null = d.path("null");
    let made = std::process::Command::new("mknod")
        .args([null.to_str().unwrap(), "c", "1", "3"])
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap()
        .success();
    if made {
        d.ok(&["convert", "a.parquet", "-o", "null", "--format", "parquet"]);
        d.ok(&[
            "-q",
            "record",
            "--duration",
            "1",
            "-o",
            "null",
            "--format",
            "csv",
        ]);
        assert!(std::fs::metadata(&null)
            .unwrap()
            .file_type()
            .is_char_device());
    }

    // A symlink to a file in another directory: the target is rewritten, the link stays.
    std::fs::create_dir(d.path("store")).unwrap();
    std::fs::write(d.path("store/real.csv"), "old").unwrap();
    std::os::unix::fs::symlink("store/real.csv", d.path("ln.csv")).unwrap();
    d.ok(&["convert", "a.parquet", "-o", "ln.csv"]);
    assert!(std::fs::symlink_metadata(d.path("ln.csv"))
        .unwrap()
        .file_type()
        .is_symlink());
    let text = std::fs::read_to_string(d.path("store/real.csv")).unwrap();
    assert!(text.contains("q_0"), "{text}");
    assert!(!d.files().iter().any(|f| f.starts_with(".pam-")));
}

#[test]
fn regular_files_keep_their_mode_and_read_only_ones_are_refused_up_front() {
    let d = Dir::new();
    recorded(&d, "a.parquet");
    std::fs::write(d.path("private.csv"), "old").unwrap();
    std::fs::set_permissions(
        d.path("private.csv"),
        std::fs::Permissions::from_mode(0o600),
    )
    .unwrap();
    d.ok(&["convert", "a.parquet", "-o", "private.csv"]);
    assert_eq!(mode(&d, "private.csv"), 0o600);
    assert!(std::fs::read_to_string(d.path("private.csv"))
        .unwrap()
        .contains("q_0"));

    std::fs::write(d.path("ro.parquet"), "keep").unwrap();
    std::fs::set_permissions(d.path("ro.parquet"), std::fs::Permissions::from_mode(0o444)).unwrap();
    // A long recording: refused before it is simulated (the message comes, nothing else).
    let r = d.run(&["record", "--duration", "600", "-o", "ro.parquet"]);
    assert_eq!(r.code, 1);
    assert!(
        r.stderr.contains("ro.parquet: is read-only"),
        "{}",
        r.stderr
    );
    assert_eq!(r.stderr.lines().count(), 1, "{}", r.stderr);
    assert_eq!(std::fs::read(d.path("ro.parquet")).unwrap(), b"keep");
    assert_eq!(mode(&d, "ro.parquet"), 0o444);
    // A directory is no output file.
    std::fs::create_dir(d.path("dir.csv")).unwrap();
    let r = d.run(&["convert", "a.parquet", "-o", "dir.csv"]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("is a directory"), "{}", r.stderr);
}

#[test]
fn binary_output_to_a_terminal_is_refused_before_the_work() {
    // `script` gives pam a terminal as stdout; its transcript goes to a file in the temp dir.
    let d = Dir::new();
    let pam = env!("CARGO_BIN_EXE_pam");
    let log = d.path("typescript");
    let out = std::process::Command::new("script")
        .args(["-q", "-e", "-c"])
        .arg(format!("{pam} record --duration 600 --format parquet"))
        .arg(&log)
        .current_dir(d.0.path())
        .stdin(std::process::Stdio::null())
        .output();
    let Ok(out) = out else {
        eprintln!("no `script` program: skipped");
        return;
    };
    let text =
        std::fs::read_to_string(&log).unwrap_or_default() + &String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("refusing to write binary Parquet to a terminal"),
        "{text}"
    );
    assert!(!text.contains("recorded"), "{text}");
}

#[test]
fn progress_rates_are_whole_numbers() {
    // On a terminal (given by `script`) the bar shows steps per second without decimals.
    let d = Dir::new();
    let pam = env!("CARGO_BIN_EXE_pam");
    let log = d.path("typescript");
    let out = std::process::Command::new("script")
        .args(["-q", "-e", "-c"])
        .arg(format!("{pam} record --duration 300 -o r.parquet"))
        .arg(&log)
        .current_dir(d.0.path())
        .stdin(std::process::Stdio::null())
        .output();
    if out.is_err() {
        eprintln!("no `script` program: skipped");
        return;
    }
    let text = std::fs::read_to_string(&log).unwrap();
    let rates: Vec<&str> = text
        .split(|c: char| c.is_whitespace() || c == '\r')
        .filter(|w| w.ends_with("/s") && w.len() > 2)
        .collect();
    assert!(!rates.is_empty(), "no progress drawn: {text}");
    for r in rates {
        let num = &r[..r.len() - 2];
        assert!(num.parse::<u64>().is_ok(), "rate `{r}` in {text}");
    }
}
