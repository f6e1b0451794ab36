//! What a caller asks of one solve beyond the scenario file (the
//! aggressiveness index and [`Overrides`] of the file's settings), validated
//! once for the command line and Python alike, each error naming the
//! parameter in the caller's own terms ([`Caller`]).

use crate::error::Error;

/// Most solver threads a run may ask for.
pub const MAX_THREADS: usize = 256;

/// Who asks: the parameter names its errors use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Caller {
    /// The `rdv` command line: `--kaggr`, `--dt`, `--max-iter`, ...
    CommandLine,
    /// The Python module: `kaggr`, `dt`, `max_iter`, ...
    Python,
    /// A log's `rdv.run` metadata (`rdv certify LOG`): `kaggr`, `dt_s`.
    Log,
}

/// A parameter a caller gives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Parameter {
    /// The aggressiveness index.
    Kaggr,
    /// The time step.
    Dt,
    /// The iteration budget.
    MaxIterations,
    /// The wall-clock budget.
    MaxTime,
    /// The solver's threads.
    Threads,
    /// A campaign's episodes flown at once.
    Jobs,
}

impl Caller {
    /// The name of `p` in this caller's terms.
    pub fn name(self, p: Parameter) -> &'static str {
        use Parameter::*;
        match (self, p) {
            (Caller::CommandLine, Kaggr) => "--kaggr",
            (Caller::CommandLine, Dt) => "--dt",
            (Caller::CommandLine, MaxIterations) => "--max-iter",
            (Caller::CommandLine, MaxTime) => "--max-time",
            (Caller::CommandLine, Threads) => "--threads",
            (Caller::CommandLine, Jobs) => "--jobs",
            (Caller::Python, Kaggr) => "kaggr",
            (Caller::Python, Dt) => "dt",
            (Caller::Python, MaxIterations) => "max_iter",
            (Caller::Python, MaxTime) => "max_time",
            (Caller::Python, Threads) => "threads",
            (Caller::Python, Jobs) => "jobs",
            (Caller::Log, Kaggr) => "the log's metadata has kaggr",
            (Caller::Log, Dt) => "the log's metadata has dt_s",
            (Caller::Log, MaxIterations) => "the log's metadata has max_iterations",
            (Caller::Log, MaxTime) => "the log's metadata has max_time_s",
            (Caller::Log, Threads) => "the log's metadata has threads",
            (Caller::Log, Jobs) => "the log's metadata has jobs",
        }
    }

    /// An [`Error::Input`] for parameter `p`.
    fn error(self, p: Parameter, value: f64, allowed: &str) -> Error {
        Error::input(self.name(p), value, allowed)
    }
}

/// Whether a solve first makes the feasibility pre-check ([`crate::precheck`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Precheck {
    /// A scenario that fails it is refused, with its reasons.
    #[default]
    Enforce,
    /// Solve anyway (to see how the solver fails on it).
    Skip,
}

/// Overrides of a scenario's settings from the command line or Python.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Overrides {
    /// Time step \[s\].
    pub dt: Option<f64>,
    /// Iteration budget.
    pub max_iterations: Option<usize>,
    /// Wall-clock budget \[s\].
    pub max_time: Option<f64>,
    /// Threads for the solver's per-knot work (`None` or 0: one per
    /// available core). The result does not depend on it.
    pub threads: Option<usize>,
    /// Whether the feasibility pre-check is made.
    pub precheck: Precheck,
}

impl Overrides {
    /// Checks every override's range (the time step is checked with the
    /// scenario, as `grid.dt_s`, and reported under the caller's name).
    pub fn check(&self, caller: Caller) -> Result<(), Error> {
        if let Some(t) = self.max_time {
            if !(t.is_finite() && t > 0.0) {
                return Err(caller.error(Parameter::MaxTime, t, "a finite number > 0"));
            }
        }
        if self.max_iterations == Some(0) {
            return Err(caller.error(Parameter::MaxIterations, 0.0, "at least 1"));
        }
        if let Some(t) = self.threads {
            check_threads(i64::try_from(t).unwrap_or(i64::MAX), caller)?;
        }
        Ok(())
    }
}

/// Checks an aggressiveness index.
pub fn check_kaggr(k: f64, caller: Caller) -> Result<f64, Error> {
    if k.is_finite() && (0.0..=1.0).contains(&k) {
        Ok(k)
    } else {
        Err(caller.error(Parameter::Kaggr, k, "0 <= k_aggr <= 1"))
    }
}

/// Checks a requested thread count and returns it: 0 means one per
/// available core.
pub fn check_threads(threads: i64, caller: Caller) -> Result<usize, Error> {
    check_count(Parameter::Threads, threads, caller)
}

/// Checks a campaign's job count (episodes flown at once) and returns it:
/// 0 means one per core, at most [`MAX_THREADS`].
pub fn check_jobs(jobs: i64, caller: Caller) -> Result<usize, Error> {
    check_count(Parameter::Jobs, jobs, caller)
}

/// A thread or job count `p` in `0..=MAX_THREADS` (0: one per core).
fn check_count(p: Parameter, n: i64, caller: Caller) -> Result<usize, Error> {
    match usize::try_from(n) {
        Ok(t) if t <= MAX_THREADS => Ok(t),
        _ => Err(caller.error(p, n as f64, "0 (one per core) to 256")),
    }
}

/// A scenario-file error about `grid.dt_s` when the time step came from the
/// caller: named as the caller's parameter instead.
pub(crate) fn as_dt_override(e: Error, caller: Caller) -> Error {
    match e {
        Error::Input {
            field,
            value,
            allowed,
        } if field == "grid.dt_s" => Error::Input {
            field: caller.name(Parameter::Dt).to_string(),
            value,
            allowed,
        },
        other => other,
    }
}
