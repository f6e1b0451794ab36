//! Solving helpers shared by the solver and replanning tests.

use rdv_core::problem::Problem;
use rdv_core::pronto::{
    solve, Environment, IterationRecord, Knot, Outcome, Settings, Silent, Workspace,
};
use rdv_core::scenario::Scenario;

/// A solve and what it gave: the problem, the outcome, the trajectory and the log.
pub struct Solved {
    pub problem: Problem,
    pub outcome: Outcome,
    pub knots: Vec<Knot>,
    pub log: Vec<IterationRecord>,
}

/// Solves `sc` at `k_aggr` with `settings` in `env`.
pub fn run(sc: &Scenario, k_aggr: f64, settings: &Settings, env: &mut dyn Environment) -> Solved {
    run_problem(Problem::new(sc, k_aggr).unwrap(), settings, env)
}

/// Solves `problem` with `settings` in `env`.
pub fn run_problem(problem: Problem, settings: &Settings, env: &mut dyn Environment) -> Solved {
    let mut knots = vec![Knot::default(); problem.knots()];
    let mut log = vec![IterationRecord::default(); 4000];
    let mut ws = Workspace::new(&mut knots, &mut log);
    let outcome = solve(&problem, settings, &mut ws, env);
    let n_log = ws.log().len();
    let n = ws.knots().len();
    knots.truncate(n);
    log.truncate(n_log);
    Solved {
        problem,
        outcome,
        knots,
        log,
    }
}

/// Solves `sc` at `k_aggr` with the default settings.
pub fn solved(sc: &Scenario, k_aggr: f64) -> Solved {
    run(sc, k_aggr, &Settings::default(), &mut Silent)
}

/// Straight `k_aggr = 0.5` solved once per test binary: the problem and its
/// converged plan.
pub fn straight_plan() -> &'static (Problem, Vec<Knot>) {
    static PLAN: std::sync::OnceLock<(Problem, Vec<Knot>)> = std::sync::OnceLock::new();
    PLAN.get_or_init(|| {
        let p = Problem::new(&Scenario::straight(), 0.5).unwrap();
        let mut knots = vec![Knot::default(); p.knots()];
        let mut ws = Workspace::new(&mut knots, &mut []);
        let status = solve(&p, &Settings::default(), &mut ws, &mut Silent).status;
        assert_eq!(status, rdv_core::pronto::Status::Converged);
        (p, knots)
    })
}
