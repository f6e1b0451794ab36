//! Solving a scenario file for one `k_aggr`: the owned [`Solution`] that the
//! summary, the MCAP logger, the CLI and the Python module all use.

#[cfg(feature = "certify")]
use crate::certify::{
    certify, certify_nlp, certify_with_shifts, Certificate, CertifyOptions, Verdict,
};
use crate::error::Error;
use crate::log::LogContents;
#[cfg(feature = "certify")]
use crate::nlp::Nlp;
use crate::nlp::Trajectory;
#[cfg(feature = "certify")]
use crate::polish::{polish, PolishOptions, PolishReport};
use crate::scenario_file::ScenarioFile;
use rdv_core::constraints::{physical_violation, quantities, CONSTRAINTS, NC};
use rdv_core::model::{NU, NX};
use rdv_core::parallel::Pool;
use rdv_core::problem::Problem;
use rdv_core::pronto::{
    solve, Environment, IterationRecord, Knot, KnotSweep, KnotWork, Outcome, Settings, Status,
    Workspace,
};
use rdv_core::solution::{dynamics_gap, rendezvous, ConstraintReport, Rendezvous};
use std::path::Path;
use std::time::Instant;

/// Most iterations kept in a solution's log.
pub const MAX_LOGGED: usize = 100_000;

/// Most solver threads a run may ask for.
pub const MAX_THREADS: usize = 256;

/// Checks a requested thread count (`--threads`, `threads=`) and returns
/// it: 0 means one per available core.
pub fn check_threads(threads: i64) -> Result<usize, Error> {
    match usize::try_from(threads) {
        Ok(t) if t <= MAX_THREADS => Ok(t),
        _ => Err(Error::input(
            "--threads",
            threads as f64,
            "0 (one per core) to 256",
        )),
    }
}

/// Overrides of a scenario's settings from the command line or Python.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Overrides {
    /// Time step \[s\].
    pub dt: Option<f64>,
    /// Iteration budget.
    pub max_iterations: Option<usize>,
    /// Wall-clock budget \[s\].
    pub max_time: Option<f64>,
    /// Threads for the solver's per-knot work (`None` or 0: one per
    /// available core). The result does not depend on it.
    pub threads: Option<usize>,
}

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
    /// States, SPEC 4 order.
    pub x: Vec<[f64; NX]>,
    /// Inputs, SPEC 4 order (the last knot repeats the previous input).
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

/// The clock, progress sink and worker threads handed to the core.
struct Env<'a> {
    start: Instant,
    progress: &'a mut dyn FnMut(&IterationRecord),
    pool: Pool,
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

/// Solves `scenario` (whose text is `text`) at `k_aggr`, reporting each
/// iteration to `progress`.
pub fn solve_scenario(
    scenario: &ScenarioFile,
    text: &str,
    k_aggr: f64,
    overrides: &Overrides,
    progress: &mut dyn FnMut(&IterationRecord),
) -> Result<Solution, Error> {
    let requested = overrides.threads.unwrap_or(0);
    let threads = check_threads(i64::try_from(requested).unwrap_or(i64::MAX))?;
    let (file, problem, settings) = build_problem(scenario, k_aggr, overrides)?;
    let pool = Pool::new(threads).map_err(|e| Error::Internal(e.to_string()))?;
    let mut knots = vec![Knot::default(); problem.knots()];
    // the log keeps at most this many iterations (the solve itself is not limited)
    let mut log = vec![IterationRecord::default(); settings.max_iterations.min(MAX_LOGGED) + 1];
    let mut ws = Workspace::new(&mut knots, &mut log);
    let mut env = Env {
        start: Instant::now(),
        progress,
        pool,
    };
    let outcome = solve(&problem, &settings, &mut ws, &mut env);
    let solve_time = env.start.elapsed().as_secs_f64();
    if let Status::InvalidSetup(why) = outcome.status {
        return Err(Error::Internal(why.to_string()));
    }
    let kn = ws.knots();
    let (report, rendezvous, dynamics_gap) = assess(&problem, kn);
    let n = kn.len();
    let t = (0..n).map(|k| problem.time(k)).collect();
    let x = kn.iter().map(|k| k.x.into()).collect();
    let u = kn
        .iter()
        .enumerate()
        .map(|(k, knot)| {
            // the last knot has no input of its own: repeat the previous one
            let src = if k + 1 == n && k > 0 {
                &kn[k - 1]
            } else {
                knot
            };
            src.u.into()
        })
        .collect();
    let log = ws.log().to_vec();
    Ok(Solution {
        scenario: file,
        scenario_text: text.to_string(),
        k_aggr,
        problem,
        settings,
        outcome,
        t,
        x,
        u,
        log,
        report,
        rendezvous,
        dynamics_gap,
        solve_time,
        threads: env.pool.threads(),
        #[cfg(feature = "certify")]
        polish: None,
        #[cfg(feature = "certify")]
        certificate: None,
        #[cfg(feature = "certify")]
        certificate_relaxed: None,
    })
}

/// The scenario with `overrides` applied, its problem at `k_aggr`, and the solver settings.
pub fn build_problem(
    scenario: &ScenarioFile,
    k_aggr: f64,
    overrides: &Overrides,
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
    let (core, settings) = file.to_core().map_err(|e| match e {
        Error::Input {
            field,
            value,
            allowed,
        } if field == "grid.dt_s" && overrides.dt.is_some() => Error::Input {
            field: "--dt".to_string(),
            value,
            allowed,
        },
        other => other,
    })?;
    let problem = Problem::new(&core, k_aggr).map_err(Error::from_core)?;
    Ok((file, problem, settings))
}

/// The problem a log (read from `path`) was solved for, rebuilt from its
/// attached scenario, `kaggr` and `dt`, and the trajectory it holds.
pub fn logged_trajectory(path: &Path, log: &LogContents) -> Result<(Problem, Trajectory), Error> {
    let bad = |m: String| Error::Usage(format!("{}: {m}", path.display()));
    let k = log
        .summary
        .get("kaggr")
        .and_then(serde_json::Value::as_f64)
        .ok_or_else(|| bad("the log's summary has no kaggr".into()))?;
    let dt = log.summary.get("dt_s").and_then(serde_json::Value::as_f64);
    let file = ScenarioFile::parse(
        &log.scenario_text,
        &format!("{} (attachment)", path.display()),
    )?;
    let overrides = Overrides {
        dt,
        ..Overrides::default()
    };
    let (_, problem, _) = build_problem(&file, k, &overrides)?;
    if log.x.len() != problem.knots() || log.u.len() != problem.knots() {
        return Err(bad(format!(
            "the log has {} knots, its problem {}",
            log.x.len(),
            problem.knots()
        )));
    }
    Ok((problem, Trajectory::from_arrays(&log.x, &log.u)))
}

#[cfg(feature = "certify")]
/// The certificate of `t` for `problem` as stated and, when that is
/// infeasible where the initial state forces it, the certificate against the
/// problem with those bounds moved: the polish's (`polished`, if it moved
/// any) or else `t`'s own violations ([`Nlp::forced_relaxation`]).
pub fn certify_trajectory(
    problem: &Problem,
    t: &Trajectory,
    polished: Option<&PolishReport>,
    options: &CertifyOptions,
) -> (Certificate, Option<Certificate>) {
    let cert = certify(problem, t, options);
    let relaxed = match polished.and_then(|p| p.shifts.as_deref()) {
        Some(s) => Some(certify_with_shifts(problem, t, s, options)),
        None if cert.verdict == Verdict::Infeasible => Nlp::new(problem)
            .forced_relaxation(t, options.feasibility_tolerance)
            .map(|nlp| certify_nlp(&nlp, t, options)),
        None => None,
    };
    (cert, relaxed)
}

/// Constraint report, rendezvous and dynamics gap of a trajectory.
fn assess(problem: &Problem, knots: &[Knot]) -> (ConstraintReport, Option<Rendezvous>, f64) {
    (
        ConstraintReport::new(problem, knots),
        rendezvous(problem, knots),
        dynamics_gap(problem, knots),
    )
}

/// Derived per-knot signals of a solution, for logs and plots.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KnotSignals {
    /// UAV position (north, east, down) \[m\].
    pub uav_position: [f64; 3],
    /// UGV position (north, east, down = 0) \[m\].
    pub ugv_position: [f64; 3],
    /// UAV heading `psi_A` \[rad\].
    pub uav_heading: f64,
    /// UAV flight path angle \[rad\].
    pub uav_flight_path: f64,
    /// UAV roll \[rad\].
    pub uav_roll: f64,
    /// UGV heading \[rad\].
    pub ugv_heading: f64,
    /// Airspeed \[m/s\].
    pub airspeed: f64,
    /// Load factor \[-\].
    pub load_factor: f64,
    /// Crab angle \[rad\].
    pub crab_angle: f64,
    /// Scaled constraint margins `-c_j` (NaN where a constraint does not apply).
    pub margins: [f64; NC],
    /// Physical violations (0 where satisfied).
    pub violations: [f64; NC],
}

impl Solution {
    /// The trajectory as the NLP sees it.
    pub fn trajectory(&self) -> Trajectory {
        Trajectory::from_arrays(&self.x, &self.u)
    }

    /// SPEC 6 cost of the trajectory held (the polished one after `Solution::polish`).
    pub fn cost(&self) -> f64 {
        #[cfg(feature = "certify")]
        if let Some(p) = &self.polish {
            return p.cost_after;
        }
        self.outcome.cost
    }

    #[cfg(feature = "certify")]
    /// Polishes the trajectory by SQP on the hard-constrained problem and
    /// replaces it with the result (the solver outcome stays PRONTO's).
    pub fn polish(&mut self, options: &PolishOptions) {
        let (t, report) = polish(&self.problem, &self.trajectory(), options);
        let (x, u) = t.to_arrays();
        self.x = x;
        self.u = u;
        let knots = t.knots();
        (self.report, self.rendezvous, self.dynamics_gap) = assess(&self.problem, &knots);
        self.polish = Some(report);
        self.certificate = None;
        self.certificate_relaxed = None;
    }

    #[cfg(feature = "certify")]
    /// Certifies the trajectory held and keeps the certificate; when the
    /// stated problem is infeasible where the initial state forces it, also
    /// certifies it against the problem with those bounds moved (the polish's
    /// if it moved them, else the trajectory's own violations).
    pub fn certify(&mut self, options: &CertifyOptions) -> &Certificate {
        let (cert, relaxed) = certify_trajectory(
            &self.problem,
            &self.trajectory(),
            self.polish.as_ref(),
            options,
        );
        self.certificate_relaxed = relaxed;
        self.certificate.insert(cert)
    }

    /// Derived signals at knot `k`.
    pub fn signals(&self, k: usize) -> KnotSignals {
        let p = &self.problem;
        let x = self.x.get(k).copied().unwrap_or([f64::NAN; NX]);
        let u = self.u.get(k).copied().unwrap_or([f64::NAN; NU]);
        let (a, g) = p.model.to_inertial(&x);
        let q = quantities(&p.model, &p.limits, &x, &u);
        let kind = p.kind(k);
        let c = rdv_core::constraints::scaled(&p.model, &p.limits, &x, &u);
        let margins = std::array::from_fn(|j| {
            if kind.applies(CONSTRAINTS[j].involves_input) {
                -c[j]
            } else {
                f64::NAN
            }
        });
        KnotSignals {
            uav_position: a.position,
            ugv_position: [g.position[0], g.position[1], 0.0],
            uav_heading: a.course - q.crab,
            uav_flight_path: a.flight_path,
            uav_roll: a.roll,
            ugv_heading: p.model.path.heading_at(g.arc_length),
            airspeed: q.airspeed,
            load_factor: q.load_factor,
            crab_angle: q.crab,
            margins,
            violations: physical_violation(&p.model, &p.limits, &x, &u),
        }
    }

    /// The default output file name: `<scenario>_k<kaggr>.mcap`.
    pub fn default_file_name(&self) -> String {
        format!("{}_k{}.mcap", self.scenario.name, format_k(self.k_aggr))
    }
}

/// `k_aggr` for file names: `0.5` -> `0.50`.
pub fn format_k(k: f64) -> String {
    format!("{k:.2}")
}
