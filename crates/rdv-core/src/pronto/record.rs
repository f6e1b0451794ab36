//! The iteration record: one accepted Newton iteration, as the solver
//! reports it to its [`Environment`](super::Environment) and keeps it in the
//! workspace's log. With the feature `serde` it is also the log message
//! (`/rdv/solver`): its field names are the log's keys.

/// Which phase of a solve an iteration belongs to (solver.md §4).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SolverPhase {
    /// The feasibility phase: the least violation the dynamics allow from a
    /// start that forces one, or a warm start's repair (logged as 1).
    Feasibility,
    /// The optimisation of the problem itself (logged as 2).
    #[default]
    Optimisation,
}

impl SolverPhase {
    /// The number the log writes (1: feasibility, 2: optimisation).
    pub fn number(self) -> u8 {
        match self {
            SolverPhase::Feasibility => 1,
            SolverPhase::Optimisation => 2,
        }
    }

    /// The phase a logged number names.
    pub fn from_number(n: u8) -> Option<Self> {
        match n {
            1 => Some(SolverPhase::Feasibility),
            2 => Some(SolverPhase::Optimisation),
            _ => None,
        }
    }

    /// Lowercase name (`feasibility`, `optimisation`).
    pub fn name(self) -> &'static str {
        match self {
            SolverPhase::Feasibility => "feasibility",
            SolverPhase::Optimisation => "optimisation",
        }
    }
}

/// One Newton iteration, as logged.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct IterationRecord {
    /// Iteration index over the whole solve (0-based).
    pub iteration: usize,
    /// Feasibility phase or optimisation.
    #[cfg_attr(feature = "serde", serde(with = "serde_support::phase"))]
    pub phase: SolverPhase,
    /// Barrier stage (0-based, counted over both phases).
    pub stage: usize,
    /// Barrier weight of the stage.
    #[cfg_attr(feature = "serde", serde(with = "serde_support::nullable"))]
    pub eps: f64,
    /// Relaxation of the stage.
    #[cfg_attr(feature = "serde", serde(with = "serde_support::nullable"))]
    pub delta: f64,
    /// Objective of model.md §6 (barrier excluded) after the step.
    #[cfg_attr(feature = "serde", serde(with = "serde_support::nullable"))]
    pub cost: f64,
    /// Barrier terms after the step.
    #[cfg_attr(feature = "serde", serde(with = "serde_support::nullable"))]
    pub barrier: f64,
    /// Newton decrement `-Dh zeta` at the start of the iteration.
    #[cfg_attr(feature = "serde", serde(with = "serde_support::nullable"))]
    pub decrement: f64,
    /// Accepted step length `gamma`.
    #[cfg_attr(feature = "serde", serde(with = "serde_support::nullable"))]
    pub step: f64,
    /// Whether the direction was first-order (Gauss-Newton).
    pub first_order: bool,
    /// Worst scaled constraint value `max c_j` after the step (> 0: violated).
    #[cfg_attr(feature = "serde", serde(with = "serde_support::nullable"))]
    pub worst_violation: f64,
    /// Seconds since the solve started (0 without a clock). Not logged: a
    /// log must not depend on the machine's speed.
    #[cfg_attr(feature = "serde", serde(skip))]
    pub elapsed: f64,
    /// Knots the iteration worked on: the horizon's `N + 1`, or fewer in a
    /// feasibility phase on a window from the start.
    pub knots: usize,
}

/// Serde helpers for logged numbers (feature `serde`).
#[cfg(feature = "serde")]
pub mod serde_support {
    /// A number that may be non-finite: written as `null` (JSON has no
    /// NaN), read back from `null` as NaN. For `#[serde(with = ...)]`.
    pub mod nullable {
        use serde::{Deserialize, Deserializer, Serializer};

        /// Writes a finite `v` as a number, anything else as `null`.
        pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
            if v.is_finite() {
                s.serialize_f64(*v)
            } else {
                s.serialize_none()
            }
        }

        /// Reads a number, or `null` as NaN.
        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
            Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
        }
    }

    /// The phase as its number (1, 2).
    pub(super) mod phase {
        use super::super::SolverPhase;
        use serde::{de::Error, Deserialize, Deserializer, Serializer};

        pub fn serialize<S: Serializer>(v: &SolverPhase, s: S) -> Result<S::Ok, S::Error> {
            s.serialize_u8(v.number())
        }

        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<SolverPhase, D::Error> {
            let n = u8::deserialize(d)?;
            SolverPhase::from_number(n).ok_or_else(|| {
                D::Error::custom("phase must be 1 (feasibility) or 2 (optimisation)")
            })
        }
    }
}
