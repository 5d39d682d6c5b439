//! The command-line surface: help, exit codes, broken pipes, generated completions and man
//! pages in sync with the CLI.

use crate::common::{pam_in, Dir};

#[test]
fn help_lists_the_working_subcommands_only() {
    let d = Dir::new();
    let r = d.ok(&["--help"]);
    let help = String::from_utf8(r.stdout).unwrap();
    for c in [
        "record",
        "filter",
        "subsample",
        "plant",
        "convert",
        "fit-gp",
        "eval-nrmse",
        "calibrate",
        "diagnose",
        "tune-bo",
        "pareto",
        "track-vrc",
        "replay-balls",
        "train-ppo",
        "eval-policy",
        "sweep",
        "merge",
    ] {
        assert!(help.contains(&format!("  {c} ")), "{c} in help");
    }
    assert!(!help.contains("generate"), "generate is hidden");
}

#[test]
fn exit_codes_usage_is_2_failure_is_1() {
    let d = Dir::new();
    assert_eq!(d.run(&["record", "--no-such-flag"]).code, 2);
    assert_eq!(d.run(&["frobnicate"]).code, 2);
    assert_eq!(d.run(&["subsample", "x.csv"]).code, 2, "-n is required");
    // A bad flag value is a usage error whatever the flag, and says what is allowed.
    for args in [
        &["record", "--excite", "warp", "-o", "x.csv"][..],
        &["record", "--duration=0", "-o", "x.csv"],
        &["record", "--duration", "-1", "-o", "x.csv"],
        &["record", "--format", "xml"],
        &["filter", "x.csv", "--order", "0"],
        &["filter", "x.csv", "--cutoff", "-3"],
        &["diagnose", "x.csv", "--model", "m.json", "--alpha", "1.5"],
        &["diagnose", "x.csv", "--model", "m.json", "--format", "yaml"],
        &["calibrate", "x.csv", "--horizon", "0"],
        &[
            "eval-nrmse",
            "x.csv",
            "--model",
            "m.json",
            "--against",
            "smoothed",
        ],
        &["fit-gp", "x.csv", "--kernel", "rbf"],
        &["convert", "x.csv", "--pressure-range", "5,1"],
        &["fit-gp", "x.csv", "--joints", "0,4"],
        &["tune-bo", "-o", "t.parquet", "--trials", "0"],
        &["subsample", "x.csv", "-n", "0"],
    ] {
        let r = d.run(args);
        assert_eq!(r.code, 2, "pam {args:?}: {}", r.stderr);
        assert!(r.stderr.contains("invalid value"), "{args:?}: {}", r.stderr);
    }
    let r = d.run(&["record", "--duration", "-1", "-o", "x.csv"]);
    assert!(r.stderr.contains("(0, 100000]"), "{}", r.stderr);
    // A file that is not there is a failure, not a usage error.
    assert_eq!(d.run(&["filter", "missing.csv", "-o", "x.csv"]).code, 1);
    assert!(d.files().is_empty(), "{:?}", d.files());
}

#[test]
fn broken_pipe_ends_quietly() {
    // The reader closes after the first bytes; pam must exit 0 without an error message.
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_pam"))
        .args(["record", "--duration", "120", "--format", "csv", "-q"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = child.stdout.take().unwrap();
    let mut buf = [0u8; 16];
    std::io::Read::read_exact(&mut out, &mut buf).unwrap();
    drop(out);
    let o = child.wait_with_output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        o.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn binary_output_needs_a_format_on_stdout() {
    let d = Dir::new();
    let r = d.run(&["record", "--duration", "1", "-o", "x.txt"]);
    assert_eq!(r.code, 1);
    assert!(
        r.stderr.contains("x.txt") && r.stderr.contains("--format"),
        "{}",
        r.stderr
    );
}

#[test]
fn plant_prints_every_effect_and_a_file_that_reads_back() {
    let d = Dir::new();
    let text = String::from_utf8(d.ok(&["plant", "--preset", "ideal"]).stdout).unwrap();
    for e in pam::plant::EFFECTS {
        assert!(text.contains(e.name), "{}", e.name);
    }
    assert!(
        text.contains("[off] thermal") && text.contains("[on ] mckibben"),
        "{text}"
    );
    let toml = d
        .ok(&["plant", "--without", "delay", "--format", "toml"])
        .stdout;
    d.write("p.toml", &toml);
    let again = d
        .ok(&["plant", "--plant", "p.toml", "--format", "toml"])
        .stdout;
    assert_eq!(toml, again);
}

/// The completions offer the values of enumerated flags and nothing hidden.
#[test]
fn completions_offer_flag_values_and_hide_developer_commands() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for f in ["pam.bash", "_pam", "pam.fish"] {
        let text = std::fs::read_to_string(root.join("completions").join(f)).unwrap();
        assert!(!text.contains("generate"), "{f} offers `generate`");
        for value in ["matern52", "equidistant", "realistic", "filtered", "mcap"] {
            assert!(text.contains(value), "{f} lacks the value `{value}`");
        }
    }
    let bash = std::fs::read_to_string(root.join("completions/pam.bash")).unwrap();
    // Every enumerated flag is a ValueEnum: the table formats, each report's formats (pareto's
    // was a free string once), what eval-nrmse compares with.
    for values in [
        "parquet mcap csv",
        "text json",
        "text toml json",
        "text csv json",
        "md csv json",
        "raw filtered",
    ] {
        assert!(
            bash.contains(&format!("\"{values}\"")),
            "bash completions lack the values `{values}`"
        );
    }
    // `--excite` offers its kinds and the named references (a reference file is accepted
    // too, but cannot be offered).
    assert!(
        bash.contains("\"slow fast mixed steps chirp random ballistic sweep pid:sine0.05 "),
        "bash completions lack the excitations"
    );
    assert!(bash.contains(" pid:hit"), "bash completions lack pid:hit");
    // Flags that take a name or something else offer the names: effects, references, the
    // state compositions of Table 3.1.
    for values in [
        "delay pressure_lag air mckibben",
        "sine0.05 sine0.1 triangle triangle-fast hit",
        "s1 s2 s3 s4 s5",
    ] {
        assert!(bash.contains(values), "bash completions lack `{values}`");
    }
    assert!(!root.join("man/pam-generate.1").exists());
}

/// Regenerates completions and man pages into a temporary directory and compares them with
/// the committed ones. Run `pam generate completions completions && pam generate man man`
/// after changing the CLI.
#[test]
fn committed_completions_and_man_pages_are_current() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = Dir::new();
    for what in ["completions", "man"] {
        let r = pam_in(d.0.path(), &["generate", what, what], None);
        assert_eq!(r.code, 0, "{}", r.stderr);
        let gen = d.path(what);
        let mut names: Vec<_> = std::fs::read_dir(&gen)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        names.sort();
        assert!(!names.is_empty());
        for n in names {
            let fresh = std::fs::read(gen.join(&n)).unwrap();
            let committed = std::fs::read(root.join(what).join(&n)).unwrap_or_else(|_| {
                panic!(
                    "{what}/{} is not committed: regenerate",
                    n.to_string_lossy()
                )
            });
            assert!(
                fresh == committed,
                "{what}/{} is stale: run `pam generate {what} {what}`",
                n.to_string_lossy()
            );
        }
    }
}
