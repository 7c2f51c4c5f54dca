//! Unsaved work kept across crashes: each session autosaves to its own
//! file in the recovery folder; a later session offers the files it finds
//! there, newest first, and never writes over them.
use std::path::{Path, PathBuf};

use crate::project::{Project, read_project};

/// The recovery folder: this session's file and the ones found waiting.
pub(super) struct Recovery {
    /// This session's autosave.
    pub own: PathBuf,
    /// Earlier sessions' files not restored or discarded yet, newest first.
    waiting: Vec<PathBuf>,
}

/// The user's state folder for faceadapt.
pub(super) fn default_dir() -> PathBuf {
    let base = std::env::var_os("XDG_STATE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/state")))
        .unwrap_or_else(std::env::temp_dir);
    base.join("faceadapt")
}

impl Recovery {
    /// This session's file in `dir`, and the files earlier sessions left.
    pub fn new(dir: &Path) -> Recovery {
        let mut waiting: Vec<(std::time::SystemTime, PathBuf)> = std::fs::read_dir(dir)
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.to_string_lossy().ends_with(".faceproj.json"))
            .map(|p| {
                (
                    p.metadata()
                        .and_then(|m| m.modified())
                        .unwrap_or(std::time::UNIX_EPOCH),
                    p,
                )
            })
            .collect();
        waiting.sort_by_key(|w| std::cmp::Reverse(w.0));
        let stamp = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_millis());
        let own = dir.join(format!(
            "session-{stamp}-{}.faceproj.json",
            std::process::id()
        ));
        Recovery {
            own,
            waiting: waiting.into_iter().map(|(_, p)| p).collect(),
        }
    }

    /// The newest waiting file that reads, with its work; files that do
    /// not read are left on disk and reported.
    pub fn next(&mut self) -> (Option<(PathBuf, Project)>, Vec<String>) {
        let mut errors = Vec::new();
        while let Some(path) = self.waiting.first().cloned() {
            match read_project(&path) {
                Ok(p) => return (Some((path, p)), errors),
                Err(e) => {
                    errors.push(format!("A recovery file could not be read: {e}"));
                    self.waiting.remove(0);
                }
            }
        }
        (None, errors)
    }

    /// Forgets a waiting file (restored or discarded): deleted from disk.
    pub fn forget(&mut self, path: &Path) {
        self.waiting.retain(|p| p != path);
        let _ = std::fs::remove_file(path);
    }
}
