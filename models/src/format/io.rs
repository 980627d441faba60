//! Files: atomic writes (temporary name, then rename), so no reader sees a half-written file.
//!
//! What an output path may be:
//! - `-`: standard output;
//! - a path that does not exist yet, or an existing regular file, which is replaced;
//! - a symbolic link to either: the file it resolves to is written (the link stays a link);
//! - anything else (a folder, a FIFO, a device, a socket) is refused, and nothing is written.
//!
//! The temporary file is `.<name>.<pid>.tmp` in the target's own folder, so the rename never
//! crosses file systems. Temporary files of the same target left by a process that no longer runs
//! (a write killed between its write and its rename) are removed by the next write.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::ModelError;

fn io_error(path: &Path, e: impl std::fmt::Display) -> ModelError {
    ModelError::Io { path: path.display().to_string(), message: e.to_string() }
}

/// Write `text` to standard output, as an error (not a panic) when that fails (a full disk, a
/// closed pipe).
pub fn write_stdout(text: &[u8]) -> Result<(), ModelError> {
    let mut out = std::io::stdout().lock();
    out.write_all(text)
        .and_then(|()| out.flush())
        .map_err(|e| ModelError::Io { path: "standard output".into(), message: e.to_string() })
}

/// The file a write to `path` replaces: `path` itself, or what a symbolic link resolves to.
/// Refuses an existing target that is not a regular file.
fn target(path: &Path) -> Result<PathBuf, ModelError> {
    let resolved = match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => match std::fs::canonicalize(path) {
            Ok(p) => p,
            // A dangling link: write the file it names.
            Err(_) => {
                let link = std::fs::read_link(path).map_err(|e| io_error(path, e))?;
                path.parent().map(|d| d.join(&link)).unwrap_or(link)
            }
        },
        _ => path.to_path_buf(),
    };
    match std::fs::metadata(&resolved) {
        Ok(m) if !m.is_file() => Err(io_error(
            path,
            "exists and is not a regular file (a folder, device, FIFO or socket); refusing to \
             replace it",
        )),
        _ => Ok(resolved),
    }
}

/// Remove `.<name>.<pid>.tmp` files beside `path` whose process no longer runs (Linux: no
/// `/proc/<pid>`; elsewhere nothing is removed).
fn remove_stale_temporaries(dir: &Path, name: &str) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let prefix = format!(".{name}.");
    for entry in entries.flatten() {
        let file = entry.file_name().to_string_lossy().into_owned();
        let Some(pid) = file.strip_prefix(&prefix).and_then(|r| r.strip_suffix(".tmp")) else {
            continue;
        };
        if pid.parse::<u32>().is_ok() && !Path::new("/proc").join(pid).exists() {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Write `bytes` to `path` (see the module's docs for what `path` may be) through a temporary
/// file in the same folder and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ModelError> {
    if path.as_os_str() == "-" {
        return write_stdout(bytes);
    }
    let target = target(path)?;
    let dir = target.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = target.file_name().ok_or_else(|| io_error(path, "not a file name"))?;
    let name = name.to_string_lossy();
    remove_stale_temporaries(dir, &name);
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, &target)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(|e| io_error(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("rigidity-io-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_regular_file_is_replaced_whole() {
        let d = scratch("regular");
        let p = d.join("a.json");
        std::fs::write(&p, "old contents, longer than the new").unwrap();
        write_atomic(&p, b"new").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1, "a temporary file was left");
    }

    #[cfg(unix)]
    #[test]
    fn a_symbolic_link_stays_a_link_and_its_file_is_written() {
        let d = scratch("link");
        let real = d.join("real.json");
        std::fs::write(&real, "old").unwrap();
        let link = d.join("link.json");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        write_atomic(&link, b"new").unwrap();
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read(&real).unwrap(), b"new");
    }

    #[test]
    fn a_folder_is_refused() {
        let d = scratch("folder");
        let e = write_atomic(&d, b"x").unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
        assert!(d.is_dir());
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn a_device_is_refused_and_left_alone() {
        let e = write_atomic(Path::new("/dev/null"), b"x").unwrap_err().to_string();
        assert!(e.contains("/dev/null") && e.contains("not a regular file"), "{e}");
        assert!(!std::fs::metadata("/dev/null").unwrap().is_file());
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn temporaries_of_dead_processes_are_removed_and_live_ones_kept() {
        let d = scratch("stale");
        // No process has a pid this large (the kernel's maximum is 2^22).
        let dead = d.join(".a.json.4294967.tmp");
        // Process 1 always runs: its temporary may be a write in flight.
        let live = d.join(".a.json.1.tmp");
        let other = d.join(".b.json.4294967.tmp");
        for p in [&dead, &live, &other] {
            std::fs::write(p, "partial").unwrap();
        }
        write_atomic(&d.join("a.json"), b"done").unwrap();
        assert!(!dead.exists(), "the dead process's temporary is still there");
        assert!(live.exists(), "a running process's temporary was removed");
        assert!(other.exists(), "another target's temporary was removed");
        assert_eq!(std::fs::read(d.join("a.json")).unwrap(), b"done");
    }
}
