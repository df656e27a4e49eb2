//! Every file Loupe writes whole (saved states, volumes, meshes, PNGs, JSON
//! results, plots) goes through `write_atomic`: a reader sees the old file
//! or the new one, never half of either. Files that grow while Loupe runs
//! are the exceptions, on purpose: the kiosk's log is flushed line by line,
//! and a depth recording (`.ldr`) ends with a marker, so a crash keeps what
//! came before and a cut file reads as truncated.
//!
//! The guarantee is the saved state's: the bytes go to a fresh temporary
//! file in the target's folder (created exclusively, so two writers never
//! share one), which is synced and then renamed over the target; the folder
//! is synced after the rename so the rename survives a power cut. On any
//! failure the temporary file is removed and the target is untouched.

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Writes whatever `fill` writes to `path` atomically; `fill` gets a
/// buffered writer on the temporary file (for encoders that stream).
pub fn write_atomic_with(path: &Path, fill: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
    let mut fill = Some(fill);
    write_hooked(path, &mut |w| (fill.take().expect("called once"))(w), &mut |_| Ok(()))
}

/// Points in an atomic write where tests inject failures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Stage {
    Created,
    Written,
    Synced,
}

/// `write_atomic_with`, calling `hook` at each stage; an error from the hook
/// fails the write there, as a failing disk would.
pub(crate) fn write_hooked(
    path: &Path,
    fill: &mut dyn FnMut(&mut dyn Write) -> io::Result<()>,
    hook: &mut dyn FnMut(Stage) -> io::Result<()>,
) -> io::Result<()> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().ok_or_else(|| {
        io::Error::new(io::ErrorKind::InvalidInput, "the path names no file (expected a file name at its end)")
    })?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let tmp = dir.join(format!(
        ".{}.{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let f = OpenOptions::new().write(true).create_new(true).open(&tmp)?;
    let written = (|| {
        hook(Stage::Created)?;
        let mut w = BufWriter::new(f);
        fill(&mut w)?;
        let f = w.into_inner().map_err(io::IntoInnerError::into_error)?;
        hook(Stage::Written)?;
        f.sync_all()?;
        hook(Stage::Synced)?;
        drop(f);
        fs::rename(&tmp, path)
    })();
    if let Err(e) = written {
        // Best effort: the error worth reporting is the write's.
        let _ = fs::remove_file(&tmp);
        return Err(e);
    }
    // The rename is durable only once the folder is synced. Some systems
    // cannot open or sync a folder; the file itself is complete either way.
    if let Ok(d) = File::open(&dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("loupe-files-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    fn leftovers(dir: &Path) -> Vec<String> {
        fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect()
    }

    #[test]
    fn a_failure_at_any_stage_keeps_the_old_file_and_leaves_nothing() {
        let dir = scratch("stages");
        let path = dir.join("out.json");
        write_atomic(&path, b"old").unwrap();
        for stage in [Stage::Created, Stage::Written, Stage::Synced] {
            let err = write_hooked(&path, &mut |w| w.write_all(b"new contents"), &mut |s| {
                if s == stage {
                    Err(io::Error::other("injected"))
                } else {
                    Ok(())
                }
            })
            .unwrap_err();
            assert_eq!(err.to_string(), "injected");
            assert_eq!(fs::read(&path).unwrap(), b"old", "{stage:?}");
            assert_eq!(leftovers(&dir), ["out.json"], "{stage:?}");
        }
        // A writer that fails half way is the same.
        let err = write_atomic_with(&path, |w| {
            w.write_all(b"half")?;
            Err(io::Error::other("encoder"))
        })
        .unwrap_err();
        assert_eq!(err.to_string(), "encoder");
        assert_eq!(fs::read(&path).unwrap(), b"old");
        assert_eq!(leftovers(&dir), ["out.json"]);
        write_atomic(&path, b"new").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"new");
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_missing_folder_or_no_file_name_is_an_error() {
        let dir = scratch("missing");
        assert!(write_atomic(&dir.join("no/such/out.png"), b"x").is_err());
        assert!(write_atomic(Path::new("/"), b"x").is_err());
        assert!(leftovers(&dir).is_empty());
        let _ = fs::remove_dir_all(&dir);
    }
}
