//! The temporary files of outputs being written ([`create`], [`finish`]):
//! each created exclusively under a unique name beside its target and
//! registered until it is renamed over the target or removed, so that a
//! SIGINT or SIGTERM ([`remove_on_signals`]) leaves none behind.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard, PoisonError};

/// The temporaries created and not yet finished, by this process.
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The registry, usable even if a thread panicked while holding it.
fn pending() -> MutexGuard<'static, Vec<PathBuf>> {
    PENDING.lock().unwrap_or_else(PoisonError::into_inner)
}

/// A new file in `dir` named `PREFIX.PID-T-N.tmp`, created exclusively (an
/// existing name, another run's, is never opened: the next `N` is tried),
/// and registered.
pub fn create(dir: &Path, prefix: &str) -> std::io::Result<(PathBuf, std::fs::File)> {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    loop {
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let name = format!("{prefix}.{}-{nanos:x}-{n}.tmp", std::process::id());
        let tmp = dir.join(name);
        // registered before it exists: a signal between the two removes nothing
        let mut registry = pending();
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(f) => {
                registry.push(tmp.clone());
                return Ok((tmp, f));
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && n < u64::MAX => continue,
            Err(e) => return Err(e),
        }
    }
}

/// Finishes a temporary: renamed over `target`, or removed (`None`), and
/// no longer registered. The registry is held across the rename, so a
/// signal handler sees the temporary either before (and removes it) or
/// after (and leaves the finished target alone).
pub fn finish(tmp: &Path, target: Option<&Path>) -> std::io::Result<()> {
    let mut registry = pending();
    let done = match target {
        Some(t) => std::fs::rename(tmp, t),
        None => std::fs::remove_file(tmp),
    };
    if done.is_ok() || target.is_none() {
        registry.retain(|p| p != tmp);
    }
    done
}

/// Removes every registered temporary (from a signal handler's thread);
/// the registry stays locked, so no write finishes after it.
fn remove_all() -> MutexGuard<'static, Vec<PathBuf>> {
    let mut registry = pending();
    for p in registry.drain(..) {
        let _ = std::fs::remove_file(p);
    }
    registry
}

/// On SIGINT, SIGTERM or SIGHUP: the temporaries removed, a one-line
/// message, and the conventional exit `128 + signal` (130 for SIGINT, 143
/// for SIGTERM). The `rdv` binary calls this first; a library user (the
/// Python module) keeps its own signal handling.
#[cfg(unix)]
pub fn remove_on_signals() -> std::io::Result<()> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])?;
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            let _held = remove_all();
            crate::files::print_err(&format!(
                "rdv: stopped by signal {sig}; no output left half-written\n"
            ));
            std::process::exit(128 + sig);
        }
    });
    Ok(())
}

/// Elsewhere: nothing to install.
#[cfg(not(unix))]
pub fn remove_on_signals() -> std::io::Result<()> {
    Ok(())
}

/// Test hook: with `RDV_TEST_WRITE_DELAY_MS` set, every output waits that
/// long between writing its temporary and renaming it, so that tests can
/// run writers concurrently and signal a run during a write.
pub fn test_delay() {
    if let Some(ms) = std::env::var("RDV_TEST_WRITE_DELAY_MS")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
    {
        std::thread::sleep(std::time::Duration::from_millis(ms.min(60_000)));
    }
}
