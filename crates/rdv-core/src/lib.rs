//! # rdv-core
//!
//! The allocation-free core of rdv: an onboard trajectory generator for a
//! fixed-wing UAV landing on a moving ground vehicle (UGV) in wind, after
//! Rucco et al. (IEEE TAES 2018). It follows `SPEC.md`; section numbers in
//! the docs refer to it.
//!
//! Data flows one way: parameters and path ([`params`], [`wind`], [`path`])
//! make a [`model::Model`]; its error dynamics are discretised by [`rk4`];
//! [`constraints`] and [`desired`] define the optimal control problem;
//! [`initial`] gives the solver's starting trajectory.
//!
//! Units are SI, angles radians, frames North-East-Down (`z` down).
//! The crate is `#![no_std]` and never allocates: the caller provides all
//! memory. The optional feature `parallel` (which needs `std`) adds
//! `parallel::Pool`, worker threads for the solver's per-knot work.
#![no_std]
#![allow(clippy::needless_range_loop, clippy::too_many_arguments)]

pub mod ad;
pub mod barrier;
pub mod constraints;
pub mod desired;
pub mod initial;
pub mod model;
#[cfg(feature = "parallel")]
pub mod parallel;
pub mod params;
pub mod path;
pub mod problem;
pub mod pronto;
pub mod rk4;
pub mod scenario;
pub mod solution;
pub mod wind;
