//! Writing files so that a reader never sees half of one: the one writer every output of the
//! tools goes through (weights, checkpoints, demonstrations, metrics, reports, maps, images).

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to a temporary file of a unique name in `path`'s folder, syncs it, renames
/// it over `path` (`tempfile`'s `persist`), then syncs the folder so that the rename itself
/// survives a power cut. A killed process leaves the old file or the new one, never a mix, and
/// two writers of the same path never share a temporary file. The file gets the permissions
/// `std::fs::File::create` would give it (0666 less the umask on Unix), not the temporary
/// file's private 0600.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut file = builder.tempfile_in(folder)?;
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

    #[cfg(unix)]
    #[test]
    fn the_file_has_the_permissions_a_plain_create_gives() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let plain = dir.path().join("plain");
        std::fs::write(&plain, b"x").unwrap();
        let atomic = dir.path().join("atomic");
        write_atomically(&atomic, b"x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&atomic), mode(&plain));
    }
}
