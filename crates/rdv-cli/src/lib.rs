//! The library the `rdv` CLI and the Python module share: scenario files,
//! solving, summaries and MCAP logs (see README.md and docs/cli.md).
//!
//! Data flows one way, and the modules import in that order only:
//! [`scenario_file`] and [`overrides`] -> [`solve`] (problem, solver,
//! [`Solution`](solve::Solution)) -> [`record`] (per knot), [`summary`],
//! [`sweep`], [`text`] -> [`log`] (write and read MCAP); [`files`] does
//! every file's input and output (with [`temporary`] the files being
//! written), [`error`] names what went wrong, [`args`] is the command
//! line's grammar (clap) and [`budget`] a command's `--max-time`.
//! [`sim`] flies a plan in disturbances; [`campaign`] flies many.
//! Offline, with the default feature `certify`: a
//! solution's trajectory -> [`nlp`] (the hard-constrained problem) ->
//! `polish` (SQP) and `certify` (KKT and inertia, with `inertia` the
//! factorisation), `qp` the clarabel wrapper both use, and `offline` their
//! place in a solution.

pub mod args;
pub mod budget;
pub mod campaign;
#[cfg(feature = "certify")]
pub mod certify;
pub mod companion;
pub mod error;
pub mod family;
pub mod files;
#[cfg(feature = "certify")]
pub mod inertia;
pub mod log;
pub mod nlp;
#[cfg(feature = "certify")]
pub mod offline;
pub mod overrides;
#[cfg(feature = "certify")]
pub mod polish;
pub mod precheck;
#[cfg(feature = "certify")]
pub mod qp;
pub mod record;
pub mod scenario_file;
pub mod sim;
pub mod solve;
pub mod summary;
pub mod sweep;
pub mod temporary;
pub mod text;

pub use error::Error;
