//! Files written whole or not at all: the bytes go to a temporary file beside the target, are
//! synced, and the temporary file is renamed over the target. A crash, a full disk or a bad
//! path leaves the old file (or none) in place, never half of a new one.
//!
//! - Only regular files are replaced. A directory, a device (`/dev/full`), a FIFO or a socket is
//!   refused with an error, so `--gantt /dev/full` cannot turn a device into a chart.
//! - A symlink is followed: the temporary file is made beside the link's target and renamed over
//!   the target, so the link stays a link and its target gets the new contents atomically. A
//!   dangling link is refused.
//! - Missing parent folders are created.
//! - Temporary files are named `.NAME.arcgen-PID.tmp`. A process killed mid-write (SIGKILL)
//!   leaves one behind; the next write to the same target removes those of processes that no
//!   longer run (on Linux, where `/proc` tells), and those of the older `.NAME.PID.tmp` naming.
//! - [`prepare`] runs the same checks and creates a probe file, so a command can find every bad
//!   output path before it spends minutes computing what goes into them.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically (see the module documentation).
///
/// # Errors
/// The target is not a regular file or a dangling link, or the temporary file cannot be
/// created, written or synced, or the rename fails.
pub fn write_atomically(path: &Path, bytes: impl AsRef<[u8]>) -> io::Result<()> {
    write_with(path, |w| w.write_all(bytes.as_ref()))
}

/// Like [`write_atomically`], with the contents streamed by `fill` into the temporary file
/// (for outputs too large to build in memory first).
pub fn write_with(path: &Path, fill: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
    let target = destination(path)?;
    remove_stale_temporaries(&target);
    let tmp = temp_path(&target);
    let written = (|| {
        let file = fs::OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        let mut w = io::BufWriter::new(file);
        fill(&mut w)?;
        let file = w.into_inner().map_err(io::IntoInnerError::into_error)?;
        file.sync_all()?;
        fs::rename(&tmp, &target)
    })();
    if written.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    written
}

/// Checks that `path` can be written: creates its parent folders, refuses what
/// [`write_atomically`] would refuse, and creates and removes a probe file beside the target.
/// Returns the file that will be written (the symlink's target for a symlink).
pub fn prepare(path: &Path) -> io::Result<PathBuf> {
    let target = destination(path)?;
    let probe = temp_path(&target);
    fs::OpenOptions::new().write(true).create_new(true).open(&probe)?;
    fs::remove_file(&probe)?;
    Ok(target)
}

/// The regular file a write to `path` replaces or creates (a symlink followed), its parent
/// folder created; an error for anything else.
fn destination(path: &Path) -> io::Result<PathBuf> {
    let refuse = |what: &str| io::Error::new(io::ErrorKind::InvalidInput, what.to_string());
    let target = match fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => match fs::canonicalize(path) {
            Ok(t) => t,
            Err(_) => return Err(refuse("is a symlink to nothing (a dangling link); arcgen does not follow it")),
        },
        _ => path.to_path_buf(),
    };
    match fs::metadata(&target) {
        Ok(m) if m.is_file() => {}
        Ok(m) if m.is_dir() => return Err(refuse("is a directory, not a file")),
        Ok(_) => {
            return Err(refuse("is not a regular file (a device, FIFO or socket); arcgen replaces only regular files"));
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => {}
        Err(e) => return Err(e),
    }
    if let Some(parent) = target.parent().filter(|p| !p.as_os_str().is_empty()) {
        fs::create_dir_all(parent)?;
    }
    Ok(target)
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned())
}

/// `DIR/.NAME.arcgen-PID.tmp` beside `path`: hidden, and distinct per process.
fn temp_path(path: &Path) -> PathBuf {
    path.with_file_name(format!(".{}.arcgen-{}.tmp", file_name(path), std::process::id()))
}

/// Removes temporary files of `path` left by processes that no longer run.
fn remove_stale_temporaries(path: &Path) {
    let name = file_name(path);
    let Some(dir) = path.parent().map(|p| if p.as_os_str().is_empty() { Path::new(".") } else { p }) else { return };
    let Ok(entries) = fs::read_dir(dir) else { return };
    let (new, old) = (format!(".{name}.arcgen-"), format!(".{name}."));
    for entry in entries.flatten() {
        let file = entry.file_name().to_string_lossy().into_owned();
        let Some(rest) = file.strip_suffix(".tmp") else { continue };
        let pid = rest.strip_prefix(&new).or_else(|| rest.strip_prefix(&old));
        let Some(pid) = pid.and_then(|p| p.parse::<u32>().ok()) else { continue };
        if pid != std::process::id() && !process_runs(pid) {
            let _ = fs::remove_file(entry.path());
        }
    }
}

/// Whether process `pid` runs; `true` where the system cannot tell (nothing is removed then).
fn process_runs(pid: u32) -> bool {
    if cfg!(target_os = "linux") { Path::new(&format!("/proc/{pid}")).exists() } else { true }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("arcgen-atomic-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> =
            fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
        v.sort();
        v
    }

    #[test]
    fn replaces_the_file_and_leaves_no_temporary() {
        let dir = dir("replace");
        let path = dir.join("out.txt");
        write_atomically(&path, "old").unwrap();
        write_atomically(&path, b"new").unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), "new");
        assert_eq!(entries(&dir), ["out.txt"], "only the target remains");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failed_write_keeps_the_old_file_and_a_directory_is_refused() {
        let dir = dir("fail");
        fs::create_dir_all(dir.join("target_is_a_dir")).unwrap();
        fs::write(dir.join("target_is_a_dir/keep"), "kept").unwrap();
        let err = write_atomically(&dir.join("target_is_a_dir"), "x").unwrap_err();
        assert_eq!(err.to_string(), "is a directory, not a file");
        assert_eq!(fs::read_to_string(dir.join("target_is_a_dir/keep")).unwrap(), "kept");
        let path = dir.join("f.txt");
        write_atomically(&path, "old").unwrap();
        let err = write_with(&path, |w| {
            w.write_all(b"half")?;
            Err(io::Error::other("disk full"))
        })
        .unwrap_err();
        assert_eq!(err.to_string(), "disk full");
        assert_eq!(fs::read_to_string(&path).unwrap(), "old", "a failed write keeps the old file");
        assert_eq!(entries(&dir), ["f.txt", "target_is_a_dir"], "the temporary file is removed");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn special_files_are_refused() {
        let err = write_atomically(Path::new("/dev/null"), "x").unwrap_err();
        assert!(err.to_string().contains("not a regular file"), "{err}");
        assert!(prepare(Path::new("/dev/null")).is_err());
    }

    #[test]
    fn a_symlink_is_followed_and_stays_a_link() {
        let dir = dir("link");
        let real = dir.join("real.json");
        fs::write(&real, "old").unwrap();
        std::os::unix::fs::symlink(&real, dir.join("link.json")).unwrap();
        write_atomically(&dir.join("link.json"), "new").unwrap();
        assert!(fs::symlink_metadata(dir.join("link.json")).unwrap().file_type().is_symlink());
        assert_eq!(fs::read_to_string(&real).unwrap(), "new");
        std::os::unix::fs::symlink(dir.join("nothing"), dir.join("dangling")).unwrap();
        let err = write_atomically(&dir.join("dangling"), "x").unwrap_err();
        assert!(err.to_string().contains("dangling"), "{err}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn stale_temporaries_of_dead_processes_are_removed() {
        let dir = dir("stale");
        // PIDs above the kernel's limit (4 194 304) never run.
        fs::write(dir.join(".e.json.99999999.tmp"), "old naming").unwrap();
        fs::write(dir.join(".e.json.arcgen-99999998.tmp"), "new naming").unwrap();
        fs::write(dir.join(".other.json.99999999.tmp"), "another target's").unwrap();
        write_atomically(&dir.join("e.json"), "{}").unwrap();
        assert_eq!(entries(&dir), [".other.json.99999999.tmp", "e.json"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn prepare_creates_parents_and_leaves_nothing() {
        let dir = dir("prepare");
        let path = dir.join("a/b/c.csv");
        assert_eq!(prepare(&path).unwrap(), path);
        assert!(dir.join("a/b").is_dir());
        assert!(entries(&dir.join("a/b")).is_empty(), "the probe is removed");
        fs::remove_dir_all(&dir).unwrap();
    }
}
