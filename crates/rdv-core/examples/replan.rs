//! The onboard loop's real-time replan, for instruction counts (callgrind)
//! that do not depend on the machine's speed: solves straight `k_aggr =
//! 0.5`, then makes `REPLANS` (default 10) real-time replans of one Newton
//! step, each from the plan shifted 10 knots after a disturbance of 0.2 m
//! and 0.05 m/s, as `benches/solve.rs`'s `replan_real_time/state` does.
//!
//!     REPLANS=0  valgrind --tool=callgrind target/release/examples/replan
//!     REPLANS=20 valgrind --tool=callgrind target/release/examples/replan
//!
//! The difference over 20 is one replan's instructions.
#![allow(missing_docs, clippy::unwrap_used)]
use rdv_core::model::state;
use rdv_core::problem::Problem;
use rdv_core::pronto::{
    solve, solve_real_time, IterationRecord, Knot, Settings, Silent, Workspace,
};
use rdv_core::scenario::Scenario;

fn main() {
    let replans: usize = std::env::var("REPLANS").map_or(10, |v| v.parse().unwrap());
    let settings = Settings::default();
    let p = Problem::new(&Scenario::straight(), 0.5).unwrap();
    let mut plan = vec![Knot::default(); p.knots()];
    let mut log = vec![IterationRecord::default(); 64];
    let first = solve(
        &p,
        &settings,
        &mut Workspace::new(&mut plan, &mut log),
        &mut Silent,
    );
    let ahead = 10;
    let mut x = plan[ahead].plan.x;
    x[state::EZ] -= 0.2;
    x[state::EV] -= 0.05;
    let p2 = p.advance(ahead, &x).unwrap();
    let mut shifted = plan.clone();
    Workspace::new(&mut shifted, &mut []).shift(ahead);
    let mut knots = shifted.clone();
    let mut decrement = f64::NAN;
    for _ in 0..replans {
        knots.copy_from_slice(&shifted);
        let out = solve_real_time(
            &p2,
            &settings,
            1,
            &mut Workspace::new(&mut knots, &mut log),
            &mut Silent,
        );
        decrement = out.decrement;
    }
    println!(
        "first plan: {} iterations; {replans} real-time replans, last decrement {decrement:.3e}",
        first.iterations
    );
}
