//! Reading and writing files: meshes and the ICT-FaceKit data.
//!
//! This is the only part of `face-core` that touches the file system.
pub mod definition;
pub mod exif;
pub mod export;
pub mod ict;
pub mod obj;
pub mod output;
pub mod pts;
pub mod report;
pub mod resolve;
pub mod views;
pub mod write;

use std::path::{Path, PathBuf};

/// An input/output failure, naming the file and what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    File {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file's content is malformed.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line (0 where the problem is not on one line).
        line: usize,
        /// What is wrong.
        message: String,
    },
}

impl IoError {
    pub(crate) fn parse(path: &Path, line: usize, message: impl Into<String>) -> IoError {
        IoError::Parse {
            path: path.to_path_buf(),
            line,
            message: message.into(),
        }
    }
}

pub(crate) fn read_to_string(path: &Path) -> Result<String, IoError> {
    std::fs::read_to_string(path).map_err(|source| IoError::File {
        path: path.to_path_buf(),
        source,
    })
}
