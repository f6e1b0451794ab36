//! Solving a scenario file for one `k_aggr`: the owned [`Solution`] that the
//! summary, the MCAP logger, the CLI and the Python module all use.

#[cfg(feature = "certify")]
use crate::certify::Certificate;
use crate::error::Error;
use crate::nlp::Trajectory;
use crate::overrides::{as_dt_override, check_kaggr, Caller, Overrides, Precheck};
#[cfg(feature = "certify")]
use crate::polish::PolishReport;
use crate::record::StateRecord;
use crate::scenario_file::ScenarioFile;
use rdv_core::model::{NU, NX};
use rdv_core::parallel::Pool;
use rdv_core::problem::Problem;
use rdv_core::pronto::{
    solve, Environment, IterationRecord, Knot, KnotSweep, KnotWork, Outcome, Settings, Status,
    Workspace,
};
use rdv_core::solution::{dynamics_gap, rendezvous, ConstraintReport, Rendezvous};
use std::time::Instant;

/// Most iterations kept in a solution's log.
pub const MAX_LOGGED: usize = 100_000;

/// A solved scenario.
#[derive(Clone, Debug)]
pub struct Solution {
    /// The scenario file it was solved from.
    pub scenario: ScenarioFile,
    /// The scenario file's text (attached to logs so runs can be reproduced).
    pub scenario_text: String,
    /// Aggressiveness index.
    pub k_aggr: f64,
    /// The problem solved.
    pub problem: Problem,
    /// Solver settings used.
    pub settings: Settings,
    /// Solver outcome.
    pub outcome: Outcome,
    /// Knot times \[s\].
    pub t: Vec<f64>,
    /// States, in the order of model.md §4.
    pub x: Vec<[f64; NX]>,
    /// Inputs, in the order of model.md §4 (the last knot repeats the previous input).
    pub u: Vec<[f64; NU]>,
    /// Iteration log.
    pub log: Vec<IterationRecord>,
    /// Constraint report.
    pub report: ConstraintReport,
    /// Rendezvous, if the UAV landed.
    pub rendezvous: Option<Rendezvous>,
    /// Largest dynamics gap of the returned trajectory.
    pub dynamics_gap: f64,
    /// Wall-clock solve time \[s\].
    pub solve_time: f64,
    /// Threads the solver's per-knot work ran on.
    pub threads: usize,
    /// The SQP polish, if run (the trajectory above is then the polished one).
    #[cfg(feature = "certify")]
    pub polish: Option<PolishReport>,
    /// The optimality certificate of the trajectory, if made.
    #[cfg(feature = "certify")]
    pub certificate: Option<Certificate>,
    /// Its certificate against the problem with the bounds moved where the
    /// initial state forces a violation (when the stated problem is infeasible there).
    #[cfg(feature = "certify")]
    pub certificate_relaxed: Option<Certificate>,
}

/// The clock, progress sink and worker threads handed to the core (by a
/// solve here, and by the simulator's onboard loop).
pub(crate) struct Env<'a> {
    start: Instant,
    progress: &'a mut dyn FnMut(&IterationRecord),
    pool: Pool,
}

impl<'a> Env<'a> {
    /// An environment whose clock starts now, with `threads` workers (0:
    /// one per core) and the progress sink `progress`.
    pub(crate) fn new(
        threads: usize,
        progress: &'a mut dyn FnMut(&IterationRecord),
    ) -> Result<Self, Error> {
        // the clock starts once the workers are up, as the solve does
        let pool = Pool::new(threads).map_err(|e| Error::Internal(e.to_string()))?;
        Ok(Self {
            start: Instant::now(),
            progress,
            pool,
        })
    }
}

impl Environment for Env<'_> {
    fn now(&mut self) -> Option<f64> {
        Some(self.start.elapsed().as_secs_f64())
    }
    fn iteration(&mut self, record: &IterationRecord) {
        (self.progress)(record);
    }
    fn for_each_knot(
        &mut self,
        knots: &mut [Knot],
        work: &KnotWork<'_>,
        sweep: &mut KnotSweep<'_>,
    ) {
        self.pool.for_each_knot(knots, work, sweep);
    }
}

/// Solves `scenario` (whose text is `text`) at `k_aggr` with `overrides`
/// (checked, errors in `caller`'s terms), reporting each iteration to
/// `progress`. A scenario that fails the feasibility pre-check
/// ([`crate::precheck`]) is an [`Error::Infeasible`], and nothing is
/// solved, unless `overrides.precheck` skips it.
pub fn solve_scenario(
    scenario: &ScenarioFile,
    text: &str,
    k_aggr: f64,
    overrides: &Overrides,
    caller: Caller,
    progress: &mut dyn FnMut(&IterationRecord),
) -> Result<Solution, Error> {
    check_kaggr(k_aggr, caller)?;
    overrides.check(caller)?;
    let (file, problem, settings) = build_problem(scenario, k_aggr, overrides, caller)?;
    // a scenario no trajectory can solve is explained, not solved
    if overrides.precheck == Precheck::Enforce {
        crate::precheck::precheck(&file.to_core()?.0, &file.name, k_aggr)?;
    }
    let mut knots = vec![Knot::default(); problem.knots()];
    // the log keeps at most this many iterations (the solve itself is not limited)
    let mut log = vec![IterationRecord::default(); settings.max_iterations.min(MAX_LOGGED) + 1];
    let mut ws = Workspace::new(&mut knots, &mut log);
    let mut env = Env::new(overrides.threads.unwrap_or(0), progress)?;
    let outcome = solve(&problem, &settings, &mut ws, &mut env);
    let solve_time = env.start.elapsed().as_secs_f64();
    if let Status::InvalidSetup(why) = outcome.status {
        return Err(Error::Internal(why.to_string()));
    }
    let kn = ws.knots();
    let n = kn.len();
    let x = kn.iter().map(|k| k.plan.x.into()).collect();
    // the last knot has no input of its own: it repeats the previous one
    let u = (0..n)
        .map(|k| kn.get(if k + 1 == n { k.saturating_sub(1) } else { k }))
        .map(|knot| knot.map_or([f64::NAN; NU], |knot| knot.plan.u.into()))
        .collect();
    let mut sol = Solution {
        scenario: file,
        scenario_text: text.to_string(),
        k_aggr,
        problem,
        settings,
        outcome,
        t: (0..n).map(|k| problem.time(k)).collect(),
        x,
        u,
        log: ws.log().to_vec(),
        report: ConstraintReport::new(&problem, &[]),
        rendezvous: None,
        dynamics_gap: f64::NAN,
        solve_time,
        threads: env.pool.threads(),
        #[cfg(feature = "certify")]
        polish: None,
        #[cfg(feature = "certify")]
        certificate: None,
        #[cfg(feature = "certify")]
        certificate_relaxed: None,
    };
    sol.assess();
    Ok(sol)
}

/// The scenario with `overrides` applied, its problem at `k_aggr`, and the solver settings.
pub fn build_problem(
    scenario: &ScenarioFile,
    k_aggr: f64,
    overrides: &Overrides,
    caller: Caller,
) -> Result<(ScenarioFile, Problem, Settings), Error> {
    let mut file = scenario.clone();
    if let Some(dt) = overrides.dt {
        file.grid.dt_s = dt;
    }
    if let Some(n) = overrides.max_iterations {
        file.solver.max_iterations = n;
    }
    if let Some(t) = overrides.max_time {
        file.solver.max_time_s = Some(t);
    }
    let (core, settings) = file.to_core().map_err(|e| match overrides.dt {
        Some(_) => as_dt_override(e, caller),
        None => e,
    })?;
    let problem = Problem::new(&core, k_aggr).map_err(Error::from_core)?;
    Ok((file, problem, settings))
}

impl Solution {
    /// The trajectory as the NLP sees it.
    pub fn trajectory(&self) -> Trajectory {
        Trajectory::from_arrays(&self.x, &self.u)
    }

    /// The cost of model.md §6 of the trajectory held (the polished one
    /// after `Solution::polish`).
    pub fn cost(&self) -> f64 {
        #[cfg(feature = "certify")]
        if let Some(p) = &self.polish {
            return p.cost_after;
        }
        self.outcome.cost
    }

    /// The constraint report, rendezvous and dynamics gap of the trajectory
    /// held. A trajectory with a non-finite number has neither rendezvous
    /// nor gap: what it would give is computed from a diverged solve.
    pub(crate) fn assess(&mut self) {
        let knots = self.trajectory().knots();
        self.report = ConstraintReport::new(&self.problem, &knots);
        if self.first_non_finite().is_some() {
            self.rendezvous = None;
            self.dynamics_gap = f64::NAN;
        } else {
            self.rendezvous = rendezvous(&self.problem, &knots);
            self.dynamics_gap = dynamics_gap(&self.problem, &knots);
        }
    }

    /// The first knot whose state or input has a non-finite number.
    pub fn first_non_finite(&self) -> Option<usize> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        (0..self.t.len()).find(|&k| {
            !(self.x.get(k).is_some_and(|x| finite(x)) && self.u.get(k).is_some_and(|u| finite(u)))
        })
    }

    /// The per-knot records of the trajectory held.
    pub fn records(&self) -> Vec<StateRecord> {
        let (p, nan_x, nan_u) = (&self.problem, [f64::NAN; NX], [f64::NAN; NU]);
        (0..self.t.len())
            .map(|k| {
                let x = self.x.get(k).unwrap_or(&nan_x);
                let u = self.u.get(k).unwrap_or(&nan_u);
                StateRecord::of(p, k, self.t.get(k).copied().unwrap_or(f64::NAN), x, u)
            })
            .collect()
    }

    /// The default output file name: `<scenario>_k<kaggr>.mcap`.
    pub fn default_file_name(&self) -> String {
        default_file_name(&self.scenario.name, self.k_aggr)
    }
}

/// The default log name of scenario `name` at `k_aggr`:
/// `<name>_k<kaggr>.mcap`, the name made safe for a file name.
pub fn default_file_name(name: &str, k_aggr: f64) -> String {
    format!(
        "{}_k{}.mcap",
        crate::scenario_file::file_name_part(name),
        format_k(k_aggr)
    )
}

/// `k_aggr` for file names, distinct for distinct values: two decimals
/// where they are exact (`0.5` -> `0.50`, `-0` -> `0.00`), otherwise the
/// shortest form that reads back as the value (`0.125`, `1e-320`).
pub fn format_k(k: f64) -> String {
    let k = k + 0.0; // -0 is 0
    let two = format!("{k:.2}");
    if two.parse::<f64>() == Ok(k) {
        two
    } else if k.abs() >= 1e-4 {
        format!("{k}")
    } else {
        format!("{k:e}")
    }
}
