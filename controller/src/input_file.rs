//! Files that users hand to arcgen (robot files, URDFs, STG graphs, estimates, calibrations),
//! read whole with a size cap, so that `/dev/zero` or a huge file by mistake fails at once
//! with a clear error instead of reading until memory runs out.

use std::fs::File;
use std::io::{self, Read};
use std::path::Path;

/// Reads `path` as UTF-8 text of at most `limit` bytes.
///
/// # Errors
/// The file cannot be opened or read, is a directory, holds more than `limit` bytes
/// (`InvalidData`, naming the limit), or is not valid UTF-8 (`InvalidData`).
pub fn read_capped(path: &Path, limit: u64) -> io::Result<String> {
    let file = File::open(path)?;
    if file.metadata()?.is_dir() {
        return Err(io::Error::new(io::ErrorKind::InvalidInput, "is a directory, not a file"));
    }
    let mut bytes = Vec::new();
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(io::Error::new(
            io::ErrorKind::InvalidData,
            format!("larger than {} MiB, the most arcgen reads from one file", limit >> 20),
        ));
    }
    String::from_utf8(bytes).map_err(|e| {
        io::Error::new(io::ErrorKind::InvalidData, format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_endless_file_is_refused_at_the_cap() {
        let err = read_capped(Path::new("/dev/zero"), 1 << 20).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidData);
        assert!(err.to_string().contains("larger than 1 MiB"), "{err}");
    }

    #[test]
    fn text_within_the_cap_is_read_and_binary_is_refused() {
        let dir = std::env::temp_dir().join(format!("arcgen-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("ok.txt"), "abc").unwrap();
        assert_eq!(read_capped(&dir.join("ok.txt"), 3).unwrap(), "abc");
        assert!(read_capped(&dir.join("ok.txt"), 2).is_err(), "one byte over the cap");
        std::fs::write(dir.join("bin"), [0x61, 0xff, 0x62]).unwrap();
        let err = read_capped(&dir.join("bin"), 100).unwrap_err();
        assert!(err.to_string().contains("not UTF-8 text (byte 1)"), "{err}");
        assert!(read_capped(&dir, 100).unwrap_err().to_string().contains("directory"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
