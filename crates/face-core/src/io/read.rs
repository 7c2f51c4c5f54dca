//! Reading input files whole, safely: only regular files (a FIFO would
//! block for ever, a device never end), at most a documented size (so that
//! a wrong path costs an error, not all memory), text without a byte-order
//! mark. Every file faceadapt reads goes through here.
use std::io::Read;
use std::path::Path;

use super::IoError;

const MB: u64 = 1 << 20;

/// The most bytes read from a text file: views, definitions, `.pts`,
/// manifests, projects.
pub const TEXT_LIMIT: u64 = 16 * MB;
/// The most bytes read from a mesh, a glTF buffer, a modes file or a photo.
pub const DATA_LIMIT: u64 = 256 * MB;

/// `path`'s bytes, refusing anything but a regular file of at most `limit`
/// bytes.
pub fn read_bytes(path: &Path, limit: u64) -> Result<Vec<u8>, IoError> {
    let file = open_regular(path)?;
    let len = file.metadata().map(|m| m.len()).unwrap_or(0);
    if len > limit {
        return Err(too_large(path, &size_text(len), limit));
    }
    capped(file, path, limit, len)
}

/// At most `limit` bytes of `reader` (`name` naming it in errors), more
/// being an error; `len` the size expected.
fn capped(reader: impl Read, name: &Path, limit: u64, len: u64) -> Result<Vec<u8>, IoError> {
    let mut bytes = Vec::with_capacity(len.min(limit) as usize);
    reader
        .take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|error| IoError::File {
            path: name.to_path_buf(),
            error,
        })?;
    if bytes.len() as u64 > limit {
        return Err(too_large(
            name,
            &format!("over {}", size_text(limit)),
            limit,
        ));
    }
    Ok(bytes)
}

fn too_large(name: &Path, size: &str, limit: u64) -> IoError {
    IoError::parse(
        name,
        0,
        format!(
            "the file is {size}; faceadapt reads at most {} from such a file",
            size_text(limit)
        ),
    )
}

fn size_text(bytes: u64) -> String {
    if bytes >= MB {
        format!("{} MB", bytes.div_ceil(MB))
    } else {
        format!("{bytes} bytes")
    }
}

/// `path`'s text, as [`read_bytes`], UTF-8 with any byte-order mark removed.
pub fn read_text(path: &Path, limit: u64) -> Result<String, IoError> {
    text(read_bytes(path, limit)?, path)
}

/// The text of `reader` (standard input, say), as [`read_text`]: at most
/// `limit` bytes, UTF-8, no byte-order mark; `name` names it in errors.
pub fn read_text_from(reader: impl Read, name: &Path, limit: u64) -> Result<String, IoError> {
    text(capped(reader, name, limit, 0)?, name)
}

fn text(bytes: Vec<u8>, name: &Path) -> Result<String, IoError> {
    let mut text = String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        IoError::parse(name, line, format!("not UTF-8 text (byte {at})"))
    })?;
    if text.starts_with('\u{feff}') {
        text.drain(..'\u{feff}'.len_utf8());
    }
    Ok(text)
}

/// Opens `path` for reading without blocking on a FIFO, and refuses it
/// unless it is a regular file.
pub fn open_regular(path: &Path) -> Result<std::fs::File, IoError> {
    let err = |error| IoError::File {
        path: path.to_path_buf(),
        error,
    };
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // Opening a FIFO for reading blocks until a writer comes; this
        // does not, and the kind is checked on the open file.
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options.open(path).map_err(err)?;
    let kind = file.metadata().map_err(err)?.file_type();
    if kind.is_file() {
        return Ok(file);
    }
    let what = if kind.is_dir() {
        "a directory"
    } else {
        "not a regular file (a pipe, socket or device)"
    };
    Err(IoError::parse(path, 0, format!("{what}: expected a file")))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("face-core-read-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn refuses_what_is_not_a_regular_file_and_too_much() {
        let d = dir("kinds");
        let e = read_text(&d, TEXT_LIMIT).unwrap_err().to_string();
        assert!(e.contains("a directory"), "{e}");
        let e = read_bytes(Path::new("/dev/zero"), TEXT_LIMIT)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("/dev/zero: not a regular file"), "{e}");
        let big = d.join("big.json");
        std::fs::write(&big, vec![b' '; 2000]).unwrap();
        let e = read_text(&big, 1000).unwrap_err().to_string();
        assert!(
            e.ends_with("is 2000 bytes; faceadapt reads at most 1000 bytes from such a file"),
            "{e}"
        );
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_refused_at_once() {
        let d = dir("fifo");
        let fifo = d.join("views.json");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if !made.is_ok_and(|s| s.success()) {
            eprintln!("skipped: mkfifo is not available");
            return;
        }
        let e = read_text(&fifo, TEXT_LIMIT).unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn text_loses_its_byte_order_mark_and_bad_bytes_name_the_line() {
        let d = dir("text");
        let f = d.join("a.json");
        std::fs::write(&f, "\u{feff}{}").unwrap();
        assert_eq!(read_text(&f, TEXT_LIMIT).unwrap(), "{}");
        std::fs::write(&f, b"{\n\n\xff}").unwrap();
        let e = read_text(&f, TEXT_LIMIT).unwrap_err().to_string();
        assert!(e.ends_with(":3: not UTF-8 text (byte 3)"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
