//! Writing files so that a reader never sees half of one: the one writer every output of the
//! tools goes through (weights, checkpoints, demonstrations, metrics, reports, maps, images).

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to a temporary file of a unique name in `path`'s folder, syncs it, renames
/// it over `path` (`tempfile`'s `persist`), then syncs the folder so that the rename itself
/// survives a power cut. A killed process leaves the old file or the new one, never a mix, and
/// two writers of the same path never share a temporary file.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut file = tempfile::NamedTempFile::new_in(folder)?;
    file.write_all(bytes)?;
    file.as_file().sync_all()?;
    file.persist(path).map_err(|e| e.error)?;
    // A folder opens read-only on Unix and can be synced; elsewhere the rename is as durable
    // as the platform makes it.
    #[cfg(unix)]
    std::fs::File::open(folder)?.sync_all()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_the_file_whole_and_leaves_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.json");
        write_atomically(&path, b"first").unwrap();
        write_atomically(&path, b"second, longer").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second, longer");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, ["out.json"]);
        let missing = dir.path().join("no/such/folder/out.json");
        assert!(write_atomically(&missing, b"x").is_err(), "a missing folder is an error");
    }
}
