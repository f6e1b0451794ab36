//! The library the `rdv` CLI and the Python module share: scenario files,
//! solving, summaries and MCAP logs (see README.md).
//!
//! Data flows one way: [`scenario_file`] -> [`run`] (problem, solver,
//! solution) -> [`summary`] and [`log`]. Offline, with the default feature
//! `certify`: a solution's trajectory -> [`nlp`] (the hard-constrained
//! problem) -> `polish` (SQP) and `certify` (KKT and inertia), with `qp` the
//! clarabel wrapper both use.

#[cfg(feature = "certify")]
pub mod certify;
pub mod error;
pub mod log;
pub mod nlp;
#[cfg(feature = "certify")]
pub mod polish;
#[cfg(feature = "certify")]
pub mod qp;
pub mod run;
pub mod scenario_file;
pub mod summary;

pub use error::Error;
