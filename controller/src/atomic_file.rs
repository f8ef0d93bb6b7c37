//! Files written whole or not at all: the bytes go to a temporary file in the target's folder,
//! are synced, and the temporary file is renamed over the target. A crash, a full disk or a
//! bad path leaves the old file (or none) in place, never half of a new one.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically; on failure the temporary file is removed.
///
/// # Errors
/// The temporary file cannot be created, written or synced, or the rename fails.
pub fn write_atomically(path: &Path, bytes: impl AsRef<[u8]>) -> io::Result<()> {
    let tmp = temp_path(path);
    let written = (|| {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes.as_ref())?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if written.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    written
}

/// `DIR/.NAME.PID.tmp` beside `path`: hidden, and distinct per process.
fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_the_file_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("arcgen-atomic-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("out.txt");
        write_atomically(&path, "old").unwrap();
        write_atomically(&path, b"new").unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), "new");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1, "only the target remains");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failed_write_keeps_the_old_file() {
        let dir = std::env::temp_dir().join(format!("arcgen-atomic-fail-{}", std::process::id()));
        fs::create_dir_all(dir.join("target_is_a_dir")).unwrap();
        fs::write(dir.join("target_is_a_dir/keep"), "kept").unwrap();
        // Renaming a file over a non-empty folder fails: the folder and its file must survive.
        assert!(write_atomically(&dir.join("target_is_a_dir"), "x").is_err());
        assert_eq!(fs::read_to_string(dir.join("target_is_a_dir/keep")).unwrap(), "kept");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1, "the temporary file is removed");
        fs::remove_dir_all(&dir).unwrap();
    }
}
