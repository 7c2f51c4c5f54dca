//! Atomic file output: each file is written to a short temporary name
//! beside its target, then renamed, so that a failed run leaves no
//! half-written file and never replaces a good one; the files of one run
//! are renamed only when all of them are written.
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::IoError;

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    write_all_atomic(&[(path, bytes)])
}

/// Writes all `files` or none: every one goes to a temporary file first;
/// only when all are written, and no target is a directory, are they
/// renamed into place. (Renames in the same directory do not fail short of
/// the disk failing between two of them.)
pub fn write_all_atomic(files: &[(&Path, &[u8])]) -> Result<(), IoError> {
    let mut temps: Vec<PathBuf> = Vec::with_capacity(files.len());
    let result = (|| {
        for &(path, bytes) in files {
            let err = |error| IoError::File {
                path: path.to_path_buf(),
                error,
            };
            if path.is_dir() {
                return Err(IoError::parse(
                    path,
                    0,
                    "is a directory: cannot write a file there",
                ));
            }
            let tmp = temporary_beside(path)?;
            temps.push(tmp.clone());
            let mut f = std::fs::File::create(&tmp).map_err(err)?;
            f.write_all(bytes).map_err(err)?;
            f.sync_all().map_err(err)?;
        }
        for (&(path, _), tmp) in files.iter().zip(&temps) {
            std::fs::rename(tmp, path).map_err(|error| IoError::File {
                path: path.to_path_buf(),
                error,
            })?;
        }
        Ok(())
    })();
    if result.is_err() {
        for tmp in &temps {
            let _ = std::fs::remove_file(tmp);
        }
    }
    result
}

/// A short name in `path`'s directory, unique to this process and call (so
/// that a target name of the file system's longest length still works and
/// parallel writers never share one), after checking the directory exists.
fn temporary_beside(path: &Path) -> Result<PathBuf, IoError> {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(IoError::File {
            path: path.to_path_buf(),
            error: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("the directory {} does not exist", dir.display()),
            ),
        });
    }
    let k = NEXT.fetch_add(1, Ordering::Relaxed);
    Ok(dir.join(format!(".fa{}-{k}.tmp", std::process::id())))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("face-core-write-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn writes_and_refuses_missing_directories() {
        let dir = dir("one");
        let target = dir.join("a.txt");
        write_atomic(&target, b"one").unwrap();
        write_atomic(&target, b"two").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"two");
        let e = write_atomic(&dir.join("missing/b.txt"), b"x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("does not exist"), "{e}");
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            1,
            "no temporary file left behind"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn all_files_or_none() {
        let dir = dir("all");
        let (a, b) = (dir.join("head.obj"), dir.join("head.mtl"));
        std::fs::write(&a, b"good").unwrap();
        std::fs::create_dir(&b).unwrap();
        let e = write_all_atomic(&[(&a, b"new"), (&b, b"new")])
            .unwrap_err()
            .to_string();
        assert!(e.contains("head.mtl: is a directory"), "{e}");
        assert_eq!(std::fs::read(&a).unwrap(), b"good", "the first is kept");
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            2,
            "no temporary left"
        );
        // The longest name a file system allows still works.
        let long = dir.join(format!("{}.glb", "x".repeat(250)));
        write_atomic(&long, b"x").unwrap();
        assert_eq!(std::fs::read(&long).unwrap(), b"x");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
