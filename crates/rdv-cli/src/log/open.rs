//! Opening an rdv log of any kind, verified ([`open`], [`verify_bytes`]):
//! the MCAP container first ([`Container::parse`]), then what the log's
//! kind requires ([`solve_log`], [`sim_log`], [`companion_log`]). `rdv inspect`, `rdv
//! certify` and Python's `read_mcap` read every log through here.

use super::companion::{companion_log, CompanionLogContents};
use super::container::Container;
use super::read::{solve_log, LogContents};
use super::sim_read::{sim_log, SimLogContents};
use crate::error::Error;
use crate::files::read_bytes;
use std::path::Path;

/// What an rdv log holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogKind {
    /// A solve (`rdv solve`: metadata `rdv.run`).
    Solve,
    /// A simulated flight (`rdv simulate`: metadata `rdv.simulate`).
    Simulation,
    /// A companion's flight (`rdv companion`: metadata `rdv.companion`).
    Companion,
}

impl LogKind {
    /// The kind of the log in `c`, from its metadata records' names.
    pub fn of(c: &Container) -> Result<Self, String> {
        for (name, _) in &c.metadata {
            match name.as_str() {
                "rdv.run" => return Ok(LogKind::Solve),
                "rdv.simulate" => return Ok(LogKind::Simulation),
                "rdv.companion" => return Ok(LogKind::Companion),
                _ => {}
            }
        }
        Err("no rdv.run, rdv.simulate or rdv.companion metadata: not written by rdv".into())
    }
}

/// A verified log of either kind (boxed: the two differ in size).
#[derive(Clone, Debug, PartialEq)]
pub enum Log {
    /// A solve's log.
    Solve(Box<LogContents>),
    /// A simulated flight's log.
    Simulation(Box<SimLogContents>),
    /// A companion's log.
    Companion(Box<CompanionLogContents>),
}

/// Verifies the bytes of a log; the error names the first defect.
pub fn verify_bytes(bytes: &[u8]) -> Result<Log, String> {
    let c = Container::parse(bytes)?;
    match LogKind::of(&c)? {
        LogKind::Solve => solve_log(&c).map(|l| Log::Solve(Box::new(l))),
        LogKind::Simulation => sim_log(&c).map(|l| Log::Simulation(Box::new(l))),
        LogKind::Companion => companion_log(&c).map(|l| Log::Companion(Box::new(l))),
    }
}

/// Reads (within the log size limit) and verifies the log at `path`.
pub fn open(path: &Path) -> Result<Log, Error> {
    let bytes = read_bytes(path)?;
    verify_bytes(&bytes)
        .map_err(|m| Error::Usage(format!("{}: not a valid rdv MCAP log: {m}", path.display())))
}
