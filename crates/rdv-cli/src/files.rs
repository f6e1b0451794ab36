//! File input and output for every command: reading inputs, checking that
//! outputs can be written before any work starts, writing them atomically,
//! and the `FILE`-or-`-` outputs that may go to standard output.

use crate::error::Error;
use std::path::{Path, PathBuf};

fn io_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Reads a text file.
pub fn read_text(path: &Path) -> Result<String, Error> {
    std::fs::read_to_string(path).map_err(|e| io_error(path, e))
}

/// Reads a binary file.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, Error> {
    std::fs::read(path).map_err(|e| io_error(path, e))
}

/// Fails early, before any solve, if `path` cannot be written.
pub fn check_writable(path: &Path) -> Result<(), Error> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        let message = format!("directory {} does not exist", dir.display());
        return Err(io_error(path, message));
    }
    let probe = dir.join(format!(".rdv-write-probe-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| io_error(path, format!("cannot write here: {e}")))?;
    let _ = std::fs::remove_file(&probe);
    if path.is_dir() {
        return Err(io_error(path, "is a directory"));
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, then a
/// rename, so a failure leaves nothing half-written.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    let name = path
        .file_name()
        .ok_or_else(|| Error::Usage(format!("{}: not a file path", path.display())))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(".tmp");
    let tmp = path.with_file_name(tmp_name);
    std::fs::write(&tmp, bytes).map_err(|e| io_error(path, e))?;
    if let Err(e) = std::fs::rename(&tmp, path) {
        let _ = std::fs::remove_file(&tmp);
        return Err(io_error(path, e));
    }
    Ok(())
}

/// Where an output that may go to standard output goes: `-` or a file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Output {
    /// Standard output.
    Stdout,
    /// A file, written atomically.
    File(PathBuf),
}

impl Output {
    /// `-` is standard output, anything else a file path.
    pub fn parse(arg: &str) -> Self {
        if arg == "-" {
            Output::Stdout
        } else {
            Output::File(PathBuf::from(arg))
        }
    }

    /// Fails early if the output cannot be written.
    pub fn check(&self) -> Result<(), Error> {
        match self {
            Output::Stdout => Ok(()),
            Output::File(p) => check_writable(p),
        }
    }

    /// Whether this is standard output.
    pub fn is_stdout(&self) -> bool {
        *self == Output::Stdout
    }

    /// Writes `text`: a line on standard output, or the file's whole content.
    pub fn write(&self, text: &str) -> Result<(), Error> {
        match self {
            Output::Stdout => {
                println!("{text}");
                Ok(())
            }
            Output::File(p) => write_atomic(p, text.as_bytes()),
        }
    }
}
