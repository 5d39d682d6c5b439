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
