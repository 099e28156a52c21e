//! Atomic output files: every file the project writes (trajectories, plots, reports, models,
//! the sweep's units) goes to a temporary sibling first and is renamed over its final path once
//! complete, so a reader, or a run killed at any instant, never sees a file cut short.
//!
//! Not from the paper: this is the house rule for outputs. The temporary file lives in the
//! target's folder (a rename is atomic only within one file system) and is hidden
//! (`.<stem>.<pid>-<n>.tmp.<ext>`), keeping the target's extension so that writers that pick
//! the format from it (the plotting backends) still can. A run killed with `kill -9` may leave
//! such a hidden temporary behind, never a partial file under the final name. The content is
//! flushed to disk (`fsync`) before the rename, so a power cut does not leave an empty file
//! either.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};

/// Distinguishes the temporaries of one process (threads may write at once).
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A temporary path beside a target, renamed over the target by [`TempPath::commit`] and
/// removed when dropped uncommitted (an error half-way leaves nothing behind).
#[derive(Debug)]
pub struct TempPath {
    temp: PathBuf,
    target: PathBuf,
    committed: bool,
}

impl TempPath {
    /// A fresh temporary path beside `target`, creating `target`'s missing parent folders.
    pub fn new(target: impl AsRef<Path>) -> Result<Self> {
        let target = target.as_ref().to_path_buf();
        let name = target.file_name().ok_or_else(|| {
            Error::invalid("output path", format!("{} names no file", target.display()))
        })?;
        let dir = target.parent().filter(|d| !d.as_os_str().is_empty());
        if let Some(dir) = dir {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        let stem = Path::new(name)
            .file_stem()
            .unwrap_or(name)
            .to_string_lossy();
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let mut temp_name = format!(".{stem}.{}-{n}.tmp", std::process::id());
        if let Some(ext) = target.extension() {
            temp_name.push('.');
            temp_name.push_str(&ext.to_string_lossy());
        }
        let temp = match dir {
            Some(dir) => dir.join(temp_name),
            None => PathBuf::from(temp_name),
        };
        Ok(Self {
            temp,
            target,
            committed: false,
        })
    }

    /// Where to write.
    pub fn path(&self) -> &Path {
        &self.temp
    }

    /// The final path.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Flushes the temporary file to disk and renames it over the target.
    pub fn commit(mut self) -> Result<()> {
        let file = File::open(&self.temp).map_err(|e| Error::io(&self.target, e))?;
        file.sync_all().map_err(|e| Error::io(&self.target, e))?;
        drop(file);
        std::fs::rename(&self.temp, &self.target).map_err(|e| Error::io(&self.target, e))?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for TempPath {
    fn drop(&mut self) {
        if !self.committed {
            // Best effort: the temporary may never have been created.
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// Writes `bytes` to `path` atomically (see the module docs), creating missing folders.
pub fn write_atomically(path: impl AsRef<Path>, bytes: &[u8]) -> Result<()> {
    write_atomically_with(path, |out| out.write_all(bytes))
}

/// Streams a file to `path` atomically: `write` fills a buffered writer on the temporary file.
pub fn write_atomically_with(
    path: impl AsRef<Path>,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let temp = TempPath::new(path)?;
    let file = File::create(temp.path()).map_err(|e| Error::io(temp.target(), e))?;
    let mut out = BufWriter::new(file);
    write(&mut out)
        .and_then(|()| out.flush())
        .map_err(|e| Error::io(temp.target(), e))?;
    drop(out);
    temp.commit()
}

/// Whether `path` is one of [`TempPath`]'s temporaries (a hidden `*.tmp` or `*.tmp.<ext>`
/// file), e.g. one a killed run left behind.
pub fn is_temporary(path: &Path) -> bool {
    let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
        return false;
    };
    let body = match Path::new(name).extension().and_then(|e| e.to_str()) {
        Some("tmp") => name,
        _ => Path::new(name)
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or(""),
    };
    name.starts_with('.') && body.ends_with(".tmp")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("swerve-atomic-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    fn listing(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn a_file_appears_whole_and_its_temporary_is_gone() {
        let dir = scratch("whole");
        let path = dir.join("nested/out.csv");
        write_atomically(&path, b"a,b\n1,2\n").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"a,b\n1,2\n");
        write_atomically(&path, b"replaced\n").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"replaced\n");
        assert_eq!(listing(&dir.join("nested")), ["out.csv"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let dir = scratch("failed");
        let path = dir.join("out.txt");
        write_atomically(&path, b"old").unwrap();
        let err = write_atomically_with(&path, |out| {
            out.write_all(b"half")?;
            Err(std::io::Error::other("disk on fire"))
        })
        .unwrap_err();
        assert!(matches!(err, Error::Io { .. }), "{err}");
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(listing(&dir), ["out.txt"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_temp_path_keeps_the_extension_and_is_recognised() {
        let dir = scratch("ext");
        let temp = TempPath::new(dir.join("figure.png")).unwrap();
        assert_eq!(temp.path().extension().unwrap(), "png");
        assert!(is_temporary(temp.path()));
        assert!(is_temporary(
            TempPath::new(dir.join("noext")).unwrap().path()
        ));
        assert!(!is_temporary(&dir.join("figure.png")));
        assert!(!is_temporary(&dir.join(".hidden.png")));
        std::fs::write(temp.path(), b"pixels").unwrap();
        temp.commit().unwrap();
        assert_eq!(listing(&dir), ["figure.png"]);
        let dropped = TempPath::new(dir.join("never.png")).unwrap();
        std::fs::write(dropped.path(), b"x").unwrap();
        drop(dropped);
        assert_eq!(listing(&dir), ["figure.png"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
