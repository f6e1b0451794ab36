//! # rdv-core
//!
//! The allocation-free core of rdv: an onboard trajectory generator for a
//! fixed-wing UAV landing on a moving ground vehicle (UGV) in wind, after
//! Rucco et al. (IEEE TAES 2018). The models are those of `docs/model.md`,
//! the solver that of `docs/solver.md` (in the repository); doc comments
//! cite their sections as `model.md §N` and `solver.md §N`.
//!
//! Data flows one way: parameters and path ([`params`], [`wind`], [`path`])
//! make a [`model::Model`]; its error dynamics are discretised by [`rk4`];
//! [`constraints`] and [`desired`] define the optimal control problem
//! ([`problem`], validated by [`validate`], its necessary conditions checked
//! by [`assessment`] before solving); [`initial`] gives the solver's
//! starting trajectory; [`pronto`] solves it; [`solution`] says what the
//! trajectory achieved.
//!
//! Units are SI, angles radians, frames North-East-Down (`z` down).
//! The crate is `#![no_std]` and never allocates: the caller provides all
//! memory. The optional feature `parallel` (which needs `std`) adds
//! `parallel::Pool`, worker threads for the solver's per-knot work; `serde`
//! derives the serialisation of the iteration record.
//!
//! A solve over caller memory (the README shows this example):
//!
//! ```
//! # fn main() -> Result<(), rdv_core::validate::InputError> {
//! use rdv_core::problem::Problem;
//! use rdv_core::pronto::{solve, IterationRecord, Knot, Settings, Silent, Status, Workspace};
//! use rdv_core::scenario::Scenario;
//!
//! let problem = Problem::new(&Scenario::straight(), 0.5)?; // validated: errors name the field
//! let mut knots = vec![Knot::default(); problem.knots()]; // or a static array
//! let mut log = [IterationRecord::default(); 64];
//! let mut ws = Workspace::new(&mut knots, &mut log);
//! let outcome = solve(&problem, &Settings::default(), &mut ws, &mut Silent);
//! assert_eq!(outcome.status, Status::Converged);
//! let plan = ws.knots(); // the trajectory: plan[k].plan.x, plan[k].plan.u, plan[k].gain()
//! # assert_eq!(plan.len(), problem.knots());
//! # Ok(())
//! # }
//! ```
#![no_std]
#![allow(clippy::needless_range_loop, clippy::too_many_arguments)]

pub mod ad;
pub mod assessment;
pub mod barrier;
pub mod constraints;
pub mod desired;
pub mod initial;
pub mod lead;
pub mod model;
pub mod onboard;
#[cfg(feature = "parallel")]
pub mod parallel;
pub mod params;
pub mod path;
pub mod problem;
pub mod pronto;
pub mod rk4;
pub mod road_speed;
pub mod scenario;
pub mod solution;
pub mod validate;
pub mod wind;
