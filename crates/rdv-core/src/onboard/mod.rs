//! The onboard loop (solver.md §8): what a companion computer runs beside
//! the autopilot. The plan in force is tracked at the control rate with
//! the projection's regulator ([`tracking`]); it is replanned at a fixed
//! period from the estimated state, warm-started from the shifted plan,
//! by real-time iterations or full solves, into a second buffer so the
//! plan in force stays readable while a replan runs ([`control`]); a
//! safety monitor ([`monitor`]) aborts the landing into a climb-out
//! ([`go_around`]) when the plan predicts a miss below the decision height
//! or replanning keeps failing. `no_std`, allocation-free, never panicking.

pub mod control;
pub mod go_around;
pub mod monitor;
pub mod settings;
pub mod tracking;

pub use control::{
    AbortReason, Command, LoopError, LoopMemory, Mode, OnboardLoop, ReplanReport, ReplanStats,
};
pub use monitor::{Miss, Prediction};
pub use settings::{GoAround, LoopSettings, Replanning, Touchdown, REAL_TIME_STEPS};
