//! The library the `rdv` CLI and the Python module share: scenario files,
//! solving, summaries and MCAP logs (see README.md).
//!
//! Data flows one way: [`scenario_file`] -> [`run`] (problem, solver,
//! solution) -> [`summary`] and [`log`].

#[cfg(feature = "certify")]
pub mod certify;
pub mod error;
pub mod log;
pub mod nlp;
#[cfg(feature = "certify")]
pub mod polish;
pub mod run;
pub mod scenario_file;
pub mod summary;

pub use error::Error;
