//! Reading and writing files: meshes and the ICT-FaceKit data.
//!
//! This is the only part of `face-core` that touches the file system.
pub mod axes;
pub mod definition;
pub mod exif;
pub mod export;
pub mod gltf_mesh;
#[cfg(any(test, feature = "eval"))]
pub mod ict;
pub mod obj;
pub mod output;
pub mod prepared;
pub mod pts;
pub mod read;
pub mod report;
pub mod resolve;
pub mod views;
pub mod vocabulary;
pub mod write;

use std::path::{Path, PathBuf};

/// An input/output failure, naming the file and what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The file could not be read or written.
    #[error("{}: {error}", printable(&path.display().to_string(), PATH_MAX))]
    File {
        /// The file.
        path: PathBuf,
        /// The OS error (not a `source`: the message says it once).
        error: std::io::Error,
    },
    /// The file's content is malformed.
    #[error(
        "{}{}: {}",
        printable(&path.display().to_string(), PATH_MAX),
        at_line(*line),
        printable(message, MESSAGE_MAX)
    )]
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

/// The most characters of a path, and of a message, an [`IoError`] shows.
const PATH_MAX: usize = 200;
const MESSAGE_MAX: usize = 600;

/// `text` safe to print: control characters escaped (so that no escape
/// code from a file reaches a terminal), at most `max` characters of it.
pub fn printable(text: &str, max: usize) -> String {
    let mut out = String::new();
    for (i, c) in text.chars().enumerate() {
        if i == max {
            let more = text.chars().count() - max;
            return format!("{out}... ({more} more characters)");
        }
        if c.is_control() {
            out.extend(c.escape_debug());
        } else {
            out.push(c);
        }
    }
    out
}

/// `text` for a message: quoted, control characters escaped (so that no
/// escape code reaches a terminal), at most 60 characters of it.
pub fn quoted(text: &str) -> String {
    const MAX: usize = 60;
    let mut out = String::from("'");
    for (i, c) in text.chars().enumerate() {
        if i == MAX {
            let more = text.chars().count() - MAX;
            return format!("{out}...' ({more} more characters)");
        }
        out.extend(c.escape_debug());
    }
    out + "'"
}

/// A name as a key in a field path (`front.points.chin`): as it is where
/// it is a plain identifier, else [`quoted`].
pub fn key(name: &str) -> String {
    let plain = !name.is_empty()
        && name.len() <= 60
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
    if plain {
        name.to_string()
    } else {
        quoted(name)
    }
}

fn at_line(line: usize) -> String {
    match line {
        0 => String::new(),
        n => format!(":{n}"),
    }
}
