//! How every output file is written, and which outputs are refused before any work.
//!
//! An output never destroys anything (STYLE.md 5):
//! - a regular file is replaced atomically: the bytes go to a temporary file beside it, which
//!   takes the old file's mode (and, for root, its owner) and is renamed over it, so a failed
//!   run leaves the old file whole; a read-only file (no write bit) is refused, also as root;
//! - a device, FIFO or socket is written into directly (streaming), so `-o /dev/null` leaves
//!   `/dev/null` a device, and a FIFO's reader gets the data;
//! - a symlink writes its target (followed through every link), which it creates if missing;
//! - a new file is created the same way as a replaced one, with mode 0666 less the umask.
//!
//! [`check_outputs`] runs before a command reads or computes anything: an output that is one
//! of the inputs (the same device and inode, or the same path) or another output, a
//! directory, or a read-only file, is refused with one line naming it.

use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` by the rules of the module doc. On any error a regular target is
/// left untouched and no temporary file remains.
pub fn write_file(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let target = resolve_links(path)?;
    match std::fs::metadata(&target) {
        Ok(m) if m.is_dir() => Err(io::Error::other("is a directory")),
        Ok(m) if !m.is_file() => {
            // Device, FIFO, socket: stream into it, never replace it.
            let mut f = std::fs::OpenOptions::new().write(true).open(&target)?;
            f.write_all(bytes)?;
            f.flush()
        }
        Ok(m) => {
            refuse_read_only(&target, &m)?;
            replace_atomically(&target, bytes, Some(&m))
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => replace_atomically(&target, bytes, None),
        Err(e) => Err(e),
    }
}

/// Why an output is refused before any work.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OutputError {
    #[error("{file}: cannot write: {why}")]
    Unwritable { file: String, why: String },
    #[error("{0}: is a directory, not an output file")]
    Directory(String),
    #[error("{file}: {why}")]
    Refused { file: String, why: String },
    #[error("{file}: is the input file {input}; refusing to overwrite an input (write elsewhere)")]
    IsInput { file: String, input: String },
    #[error("{0}: is named as two outputs; give each output its own file")]
    Twice(String),
}

/// Refuses outputs that would destroy an input or each other, before any work. `inputs` and
/// `outputs` are the paths as the user gave them; `-` (standard streams) is skipped. The
/// message names the output and says what it clashes with.
pub fn check_outputs(inputs: &[&Path], outputs: &[&Path]) -> Result<(), OutputError> {
    let real = |p: &Path| p.as_os_str() != "-";
    let mut seen: Vec<(&Path, Identity)> = Vec::new();
    for &input in inputs.iter().filter(|p| real(p)) {
        if let Some(id) = identity(input) {
            seen.push((input, id));
        }
    }
    let n_inputs = seen.len();
    for &out in outputs.iter().filter(|p| real(p)) {
        let name = out.display();
        let file = || name.to_string();
        let target = resolve_links(out).map_err(|e| OutputError::Unwritable {
            file: file(),
            why: e.to_string(),
        })?;
        if let Ok(m) = std::fs::metadata(&target) {
            if m.is_dir() {
                return Err(OutputError::Directory(file()));
            }
            if m.is_file() {
                refuse_read_only(&target, &m).map_err(|e| OutputError::Refused {
                    file: file(),
                    why: e.to_string(),
                })?;
            } else {
                // Devices and FIFOs are streams: writing one twice or reading it is no loss.
                continue;
            }
        }
        let Some(id) = identity(out) else {
            continue;
        };
        if let Some((k, (other, _))) = seen.iter().enumerate().find(|(_, (_, o))| *o == id) {
            return Err(if k < n_inputs {
                OutputError::IsInput {
                    file: file(),
                    input: other.display().to_string(),
                }
            } else {
                OutputError::Twice(file())
            });
        }
        seen.push((out, id));
    }
    Ok(())
}

/// What makes two paths the same file: device and inode when it exists (hard links, bind
/// mounts, `./x` against `x`), else the absolute path its links lead to.
#[derive(Debug, PartialEq)]
enum Identity {
    Inode(u64, u64),
    Path(PathBuf),
}

fn identity(p: &Path) -> Option<Identity> {
    let target = resolve_links(p).ok()?;
    match std::fs::metadata(&target) {
        Ok(m) => {
            if !m.is_file() {
                return None;
            }
            #[cfg(unix)]
            {
                use std::os::unix::fs::MetadataExt;
                Some(Identity::Inode(m.dev(), m.ino()))
            }
            #[cfg(not(unix))]
            {
                std::fs::canonicalize(&target).ok().map(Identity::Path)
            }
        }
        Err(_) => {
            // A file still to be made: the same directory and name is the same file.
            let dir = match target.parent() {
                Some(d) if !d.as_os_str().is_empty() => d,
                _ => Path::new("."),
            };
            let dir = std::fs::canonicalize(dir).ok()?;
            Some(Identity::Path(dir.join(target.file_name()?)))
        }
    }
}

/// Follows symlinks from `path` to the file they lead to (which need not exist). A relative
/// link is read against the directory of the link.
fn resolve_links(path: &Path) -> io::Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let link = std::fs::read_link(&p)?;
                p = match p.parent() {
                    Some(dir) if link.is_relative() => dir.join(link),
                    _ => link,
                };
            }
            _ => return Ok(p),
        }
    }
    Err(io::Error::other("too many levels of symbolic links"))
}

/// A regular file without any write bit is not ours to replace (root could, and must not).
fn refuse_read_only(path: &Path, m: &std::fs::Metadata) -> io::Result<()> {
    if m.permissions().readonly() {
        return Err(io::Error::new(
            io::ErrorKind::PermissionDenied,
            "is read-only; refusing to replace it (make it writable or write elsewhere)",
        ));
    }
    // Not root and not writable by us: opening for writing (without truncating) says so.
    std::fs::OpenOptions::new().write(true).open(path).map(drop)
}

/// Writes a temporary file in `path`'s directory and renames it over `path`, with the mode
/// (and, where permitted, the owner) of the file it replaces.
fn replace_atomically(
    path: &Path,
    bytes: &[u8],
    old: Option<&std::fs::Metadata>,
) -> io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".pam-").suffix(".tmp");
    // NamedTempFile defaults to 0600; a new output gets the usual 0666 less the umask (the
    // kernel applies it on creation), like any file a command-line tool writes.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder.tempfile_in(dir)?;
    tmp.write_all(bytes)?;
    tmp.flush()?;
    if let Some(m) = old {
        // The umask does not apply to an explicit chmod: the replaced file's mode is kept.
        std::fs::set_permissions(tmp.path(), m.permissions())?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            // Only root may give a file away; for anyone else the owner is already theirs.
            let _ = std::os::unix::fs::chown(tmp.path(), Some(m.uid()), Some(m.gid()));
        }
    }
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regular_files_are_replaced_keeping_their_mode_and_read_only_ones_refused() {
        use std::os::unix::fs::PermissionsExt;
        let d = tempfile::tempdir().unwrap();
        let f = d.path().join("a.txt");
        std::fs::write(&f, "old").unwrap();
        std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o640)).unwrap();
        write_file(&f, b"new").unwrap();
        assert_eq!(std::fs::read(&f).unwrap(), b"new");
        let mode = std::fs::metadata(&f).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o640);

        std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o444)).unwrap();
        let e = write_file(&f, b"newer").unwrap_err();
        assert!(e.to_string().contains("read-only"), "{e}");
        assert_eq!(std::fs::read(&f).unwrap(), b"new");
        let mode = std::fs::metadata(&f).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o444);
        // No temporary file left behind.
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    }

    #[test]
    fn symlinks_write_their_target_and_fifos_are_streamed_into() {
        let d = tempfile::tempdir().unwrap();
        let target = d.path().join("real.txt");
        std::fs::write(&target, "old").unwrap();
        let link = d.path().join("link.txt");
        std::os::unix::fs::symlink("real.txt", &link).unwrap();
        write_file(&link, b"via link").unwrap();
        assert!(std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(std::fs::read(&target).unwrap(), b"via link");
        // A dangling link creates its target.
        let dangling = d.path().join("dangling");
        std::os::unix::fs::symlink("made.txt", &dangling).unwrap();
        write_file(&dangling, b"made").unwrap();
        assert_eq!(std::fs::read(d.path().join("made.txt")).unwrap(), b"made");

        let fifo = d.path().join("fifo");
        let st = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap();
        assert!(st.success());
        let f2 = fifo.clone();
        let reader = std::thread::spawn(move || std::fs::read(&f2).unwrap());
        write_file(&fifo, b"streamed").unwrap();
        assert_eq!(reader.join().unwrap(), b"streamed");
        use std::os::unix::fs::FileTypeExt;
        assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
    }

    #[test]
    fn outputs_that_are_inputs_or_each_other_are_refused() {
        let d = tempfile::tempdir().unwrap();
        let a = d.path().join("a.parquet");
        std::fs::write(&a, "x").unwrap();
        let hard = d.path().join("hard.parquet");
        std::fs::hard_link(&a, &hard).unwrap();
        let sym = d.path().join("sym.parquet");
        std::os::unix::fs::symlink(&a, &sym).unwrap();
        let other = d.path().join("b.parquet");
        for out in [&a, &hard, &sym] {
            let e = check_outputs(&[&a], &[out]).unwrap_err().to_string();
            assert!(e.contains("is the input file"), "{e}");
        }
        // The same path spelled another way.
        let dotted = d.path().join(".").join("a.parquet");
        assert!(check_outputs(&[&a], &[&dotted]).is_err());
        assert!(check_outputs(&[&a], &[&other]).is_ok());
        // Two outputs naming one new file.
        let e = check_outputs(&[&a], &[&other, &d.path().join("./b.parquet")])
            .unwrap_err()
            .to_string();
        assert!(e.contains("two outputs"), "{e}");
        assert!(check_outputs(&[Path::new("-")], &[Path::new("-")]).is_ok());
        let e = check_outputs(&[], &[d.path()]).unwrap_err().to_string();
        assert!(e.contains("is a directory"), "{e}");
    }
}
