//! File input and output for every command: reading inputs, checking that
//! outputs can be written before any work starts, writing them atomically,
//! and the `FILE`-or-`-` outputs that may go to standard output.

use crate::error::Error;
use crate::temporary;
use std::path::{Path, PathBuf};

fn io_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Most bytes a scenario file may have (1 MiB; the built-in ones have 5 kB).
pub const SCENARIO_LIMIT: u64 = 1 << 20;

/// Most bytes a log may have by default (4 GiB; a straight solve's log has
/// about 1 MB, a simulated flight's about 6 MB); `--max-log-bytes` or the
/// environment variable `RDV_MAX_LOG_BYTES` sets another limit.
pub const LOG_LIMIT: u64 = 4 << 30;

/// The limit set by [`set_log_limit`] (0: none set).
static LOG_LIMIT_SET: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Sets the log limit for this process (`--max-log-bytes`) \[bytes\].
pub fn set_log_limit(bytes: u64) {
    LOG_LIMIT_SET.store(bytes, std::sync::atomic::Ordering::Relaxed);
}

/// The log limit in effect: the one set by [`set_log_limit`], else
/// `RDV_MAX_LOG_BYTES` if it is set to a whole number, else [`LOG_LIMIT`].
pub fn log_limit() -> u64 {
    match LOG_LIMIT_SET.load(std::sync::atomic::Ordering::Relaxed) {
        0 => std::env::var("RDV_MAX_LOG_BYTES")
            .ok()
            .and_then(|v| v.trim().parse().ok())
            .unwrap_or(LOG_LIMIT),
        set => set,
    }
}

/// What a path that is not a regular file is.
fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_dir() {
        return "directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "FIFO";
        }
        if t.is_char_device() || t.is_block_device() {
            return "device";
        }
        if t.is_socket() {
            return "socket";
        }
    }
    "special file"
}

/// Reads at most `limit` bytes of the regular file at `path` (`what` names
/// it in errors): anything else (a device, a FIFO, a directory) is refused
/// without being opened, so nothing blocks or reads forever.
fn read_limited(path: &Path, limit: u64, what: &str) -> Result<Vec<u8>, Error> {
    let meta = std::fs::metadata(path).map_err(|e| io_error(path, e))?;
    if !meta.is_file() {
        let message = format!(
            "not a regular file (a {}); a {what} must be a regular file",
            kind_of(&meta)
        );
        return Err(io_error(path, message));
    }
    let raise = if what == "log" {
        " (--max-log-bytes raises it)"
    } else {
        ""
    };
    let over = |len: u64| {
        io_error(
            path,
            format!("{len} bytes, over the {limit}-byte limit of a {what}{raise}"),
        )
    };
    if meta.len() > limit {
        return Err(over(meta.len()));
    }
    let file = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
    // a file that grew while it was read is refused too
    read_at_most(file, limit)
        .map_err(|e| io_error(path, e))?
        .ok_or_else(|| over(limit.saturating_add(1)))
}

/// Reads `r` to its end, or `None` once it has given more than `limit`
/// bytes (reading one past the limit, never more).
fn read_at_most(r: impl std::io::Read, limit: u64) -> std::io::Result<Option<Vec<u8>>> {
    use std::io::Read;
    let mut bytes = Vec::new();
    r.take(limit.saturating_add(1)).read_to_end(&mut bytes)?;
    Ok((bytes.len() as u64 <= limit).then_some(bytes))
}

/// Whether an input path is `-`: standard input.
pub fn is_stdin(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Reads a scenario file (UTF-8, at most [`SCENARIO_LIMIT`] bytes, a
/// regular file), or standard input for `-` (within the same limit).
pub fn read_text(path: &Path) -> Result<String, Error> {
    let bytes = if is_stdin(path) {
        read_stdin(SCENARIO_LIMIT, "scenario file")?
    } else {
        read_limited(path, SCENARIO_LIMIT, "scenario file")?
    };
    String::from_utf8(bytes).map_err(|e| io_error(path, format!("not UTF-8 text: {e}")))
}

/// Reads standard input to its end, refused past `limit` bytes.
fn read_stdin(limit: u64, what: &str) -> Result<Vec<u8>, Error> {
    let name = Path::new("standard input");
    read_at_most(std::io::stdin().lock(), limit)
        .map_err(|e| io_error(name, e))?
        .ok_or_else(|| io_error(name, format!("over the {limit}-byte limit of a {what}")))
}

/// Most bytes of a campaign's episode table (about a million rows).
pub const TABLE_LIMIT: u64 = 1 << 30;

/// Reads a campaign's episode table (UTF-8, at most [`TABLE_LIMIT`]
/// bytes, a regular file).
pub fn read_table(path: &Path) -> Result<String, Error> {
    let bytes = read_limited(path, TABLE_LIMIT, "episode table")?;
    String::from_utf8(bytes).map_err(|e| io_error(path, format!("not UTF-8 text: {e}")))
}

/// Reads a log (at most [`log_limit`] bytes, a regular file).
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, Error> {
    read_limited(path, log_limit(), "log")
}

/// The file an output path names: a symlink's target (so the link
/// survives and its target is what is checked and replaced), else the
/// path itself.
fn output_target(path: &Path) -> Result<PathBuf, Error> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => std::fs::canonicalize(path).map_err(|e| {
            io_error(
                path,
                format!("a symlink whose target cannot be resolved: {e}"),
            )
        }),
        _ => Ok(path.to_path_buf()),
    }
}

/// [`output_target`], refused if it exists and is not a regular file.
fn regular_target(path: &Path) -> Result<PathBuf, Error> {
    let target = output_target(path)?;
    if let Ok(meta) = std::fs::metadata(&target) {
        if !meta.is_file() {
            let message = format!(
                "not a regular file (a {}): rdv writes its outputs only as regular files",
                kind_of(&meta)
            );
            return Err(io_error(path, message));
        }
    }
    Ok(target)
}

/// Fails early, before any solve, if `path` cannot be written: its
/// directory must exist and be writable, and an existing target (for a
/// symlink, the file it points to) must be a regular file, never a device,
/// FIFO or directory.
pub fn check_writable(path: &Path) -> Result<(), Error> {
    let target = regular_target(path)?;
    let dir = directory_of(&target);
    if !dir.is_dir() {
        let message = format!("directory {} does not exist", dir.display());
        return Err(io_error(path, message));
    }
    let (probe, file) = temporary::create(&dir, ".rdv-write-probe")
        .map_err(|e| io_error(path, format!("cannot write here: {e}")))?;
    drop(file);
    let _ = temporary::finish(&probe, None);
    Ok(())
}

/// The directory a file path is in (`.` for a bare name).
fn directory_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Writes `bytes` to `path` atomically: a uniquely named temporary file
/// beside its target (created exclusively, so concurrent runs never share
/// one), written and synced, then renamed over the target; any failure
/// removes the temporary and leaves the target as it was. A symlink's
/// target is written and the link kept; a target that is not a regular
/// file is refused.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    use std::io::Write;
    let target = regular_target(path)?;
    let name = target
        .file_name()
        .ok_or_else(|| Error::Usage(format!("{}: not a file path", path.display())))?;
    let prefix = format!(".{}", name.to_string_lossy());
    let (tmp, mut file) =
        temporary::create(&directory_of(&target), &prefix).map_err(|e| io_error(path, e))?;
    let written = file.write_all(bytes).and_then(|()| file.sync_all());
    drop(file);
    temporary::test_delay();
    let done = written.and_then(|()| temporary::finish(&tmp, Some(&target)));
    if let Err(e) = done {
        let _ = temporary::finish(&tmp, None);
        return Err(io_error(path, e));
    }
    Ok(())
}

/// Whether `a` and `b` are the same file: by device and inode when both
/// exist (hard links, `./x` and `x`), else by their resolved paths.
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
    }
    let resolved = |p: &Path| -> Option<PathBuf> {
        let target = output_target(p).ok()?;
        let dir = std::fs::canonicalize(directory_of(&target)).ok()?;
        Some(dir.join(target.file_name()?))
    };
    match (resolved(a), resolved(b)) {
        (Some(x), Some(y)) => x == y,
        _ => false,
    }
}

/// Checks, before any work, that no output is an input and no two outputs
/// are one file (`(what, path)` pairs name them in the error: `--out`,
/// `--scenario`, ...).
pub fn check_distinct(inputs: &[(&str, &Path)], outputs: &[(&str, &Path)]) -> Result<(), Error> {
    for (i, (what, out)) in outputs.iter().enumerate() {
        let clash = inputs
            .iter()
            .chain(outputs.get(..i).unwrap_or(&[]).iter())
            .find(|(_, other)| same_file(out, other));
        if let Some((other, _)) = clash {
            return Err(Error::Usage(format!(
                "{what} {} is the same file as {other}: refused, it would be overwritten",
                out.display()
            )));
        }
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

    /// The file, unless this is standard output.
    pub fn path(&self) -> Option<&Path> {
        match self {
            Output::Stdout => None,
            Output::File(p) => Some(p),
        }
    }

    /// Whether this is standard output.
    pub fn is_stdout(&self) -> bool {
        *self == Output::Stdout
    }

    /// Writes `text`: a line on standard output, or the file's whole content.
    pub fn write(&self, text: &str) -> Result<(), Error> {
        match self {
            Output::Stdout => print_out(&format!("{text}\n")),
            Output::File(p) => write_atomic(p, text.as_bytes()),
        }
    }
}

/// Writes `text` to standard output and flushes it: a reader that closed
/// the pipe is [`Error::ClosedOutput`], any other failure (a full device)
/// [`Error::Output`]; never a panic.
pub fn print_out(text: &str) -> Result<(), Error> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::BrokenPipe => Error::ClosedOutput,
            _ => Error::Output(e.to_string()),
        })
}

/// Writes `text` to standard error, ignoring failures (progress and error
/// messages have nowhere else to go).
pub fn print_err(text: &str) {
    use std::io::Write;
    let _ = std::io::stderr().lock().write_all(text.as_bytes());
}
