//! Running the binary and reading what it wrote.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use pam::data::{read_table, Table};

pub struct Run {
    pub code: i32,
    pub stdout: Vec<u8>,
    pub stderr: String,
}

pub fn pam_in(dir: &Path, args: &[&str], stdin: Option<&[u8]>) -> Run {
    use std::io::Write;
    let mut child = Command::new(env!("CARGO_BIN_EXE_pam"))
        .args(args)
        .current_dir(dir)
        .stdin(if stdin.is_some() {
            Stdio::piped()
        } else {
            Stdio::null()
        })
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn pam");
    if let Some(input) = stdin {
        let mut s = child.stdin.take().unwrap();
        let _ = s.write_all(input);
    }
    let Output {
        status,
        stdout,
        stderr,
    } = child.wait_with_output().unwrap();
    Run {
        code: status.code().unwrap_or(-1),
        stdout,
        stderr: String::from_utf8_lossy(&stderr).into_owned(),
    }
}

pub struct Dir(pub tempfile::TempDir);

impl Dir {
    pub fn new() -> Dir {
        Dir(tempfile::tempdir().unwrap())
    }
    pub fn path(&self, name: &str) -> PathBuf {
        self.0.path().join(name)
    }
    /// Runs pam here; panics with stderr unless it exits 0.
    pub fn ok(&self, args: &[&str]) -> Run {
        let r = pam_in(self.0.path(), args, None);
        assert_eq!(r.code, 0, "pam {args:?} failed: {}", r.stderr);
        r
    }
    pub fn run(&self, args: &[&str]) -> Run {
        pam_in(self.0.path(), args, None)
    }
    pub fn run_stdin(&self, args: &[&str], input: &[u8]) -> Run {
        pam_in(self.0.path(), args, Some(input))
    }
    pub fn read(&self, name: &str) -> Table {
        read_table(Some(&self.path(name)), None).unwrap()
    }
    pub fn write(&self, name: &str, content: &[u8]) {
        std::fs::write(self.path(name), content).unwrap();
    }
    /// Files in the directory (to check that nothing partial was left behind).
    pub fn files(&self) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(self.0.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }
}

pub fn col<'a>(t: &'a Table, name: &str) -> &'a [f64] {
    t.f64(name)
        .unwrap_or_else(|| panic!("no f64 column {name}"))
}

/// The packages the interop tests use, as pip requirements (pandas restores `attrs` from
/// `PANDAS_ATTRS` since 2.1; pyarrow verifies page checksums since 14).
const PY_PACKAGES: &[&str] = &["mcap", "pyarrow>=14", "pandas>=2.1"];

/// Whether the interop tests are switched off (`PAM_SKIP_PYTHON=1`): an explicit opt-out only,
/// not what happens when Python or its packages are missing (then the tests fail).
pub fn skip_python() -> bool {
    std::env::var_os("PAM_SKIP_PYTHON").is_some_and(|v| v != "0" && !v.is_empty())
}

/// A Python interpreter with the packages of `PY_PACKAGES`, from nothing but `python3` and
/// the package index: a venv `pam-pyenv` made once in the build directory and reused by
/// later runs. Made once per test process (`OnceLock`) and, across processes, built in a
/// directory of its own beside it and renamed into place, so that a run never sees a half
/// made one (two processes racing both build; one rename wins, the other's copy is dropped).
/// Where `python3 -m venv` is missing, `pip install --target` and a wrapper that sets
/// PYTHONPATH stand in.
pub fn python() -> PathBuf {
    static PYTHON: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    PYTHON.get_or_init(make_python).clone()
}

fn make_python() -> PathBuf {
    let base = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let root = base.join("pam-pyenv");
    let exe = root.join("bin").join("python");
    let marker = root.join("pam-packages.txt");
    let wanted = PY_PACKAGES.join("\n");
    let usable = |exe: &Path| {
        Command::new(exe)
            .args(["-c", "import mcap, pyarrow, pandas"])
            .output()
            .is_ok_and(|o| o.status.success())
    };
    if std::fs::read_to_string(&marker).is_ok_and(|m| m == wanted) && usable(&exe) {
        return exe;
    }
    let fail = |what: &str, out: Option<&Output>| -> ! {
        panic!(
            "cannot make the Python environment for the interop tests ({what}; set \
             PAM_SKIP_PYTHON=1 to skip them): {}",
            out.map_or(String::new(), |o| String::from_utf8_lossy(&o.stderr)
                .into_owned())
        )
    };
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    let tmp = base.join(format!("pam-pyenv.tmp-{}-{nanos}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let run = |cmd: &mut Command| cmd.output().unwrap_or_else(|e| fail(&e.to_string(), None));
    let venv = run(Command::new("python3").args(["-m", "venv"]).arg(&tmp));
    let pip = |python: &Path, target: Option<&Path>| {
        let mut cmd = Command::new(python);
        cmd.args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
        ]);
        if let Some(t) = target {
            cmd.arg("--target").arg(t);
        }
        let out = run(cmd.args(PY_PACKAGES));
        if !out.status.success() {
            fail("pip install failed", Some(&out));
        }
    };
    if venv.status.success() {
        pip(&tmp.join("bin").join("python"), None);
    } else {
        // No venv module (Debian without python3-venv): packages in a directory of their
        // own, and a wrapper that puts it on the path. It finds the directory from its own
        // location, so it still works after the rename.
        pip(Path::new("python3"), Some(&tmp.join("site")));
        std::fs::create_dir_all(tmp.join("bin")).unwrap();
        let wrapper = tmp.join("bin").join("python");
        std::fs::write(
            &wrapper,
            "#!/bin/sh\nd=$(cd \"$(dirname \"$0\")/..\" && pwd)\n\
             PYTHONPATH=\"$d/site${PYTHONPATH:+:$PYTHONPATH}\" exec python3 \"$@\"\n",
        )
        .unwrap();
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&wrapper, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    std::fs::write(tmp.join("pam-packages.txt"), &wanted).unwrap();
    // A stale environment (other packages) makes way; then the first rename wins.
    if root.exists() && !(std::fs::read_to_string(&marker).is_ok_and(|m| m == wanted)) {
        let _ = std::fs::remove_dir_all(&root);
    }
    if std::fs::rename(&tmp, &root).is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    if !usable(&exe) {
        fail(
            "the environment does not import mcap, pyarrow and pandas",
            None,
        );
    }
    exe
}

/// Runs a Python script with `args`; panics with its stderr unless it succeeds, and returns
/// its stdout.
pub fn run_python(script: &str, args: &[&Path]) -> String {
    let out = Command::new(python())
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .expect("run python");
    assert!(
        out.status.success(),
        "python failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}
