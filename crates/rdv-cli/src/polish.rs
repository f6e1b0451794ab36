//! SQP polish of a trajectory on the hard-constrained NLP ([`crate::nlp`]):
//! PRONTO's answer is the optimum of the barrier-relaxed problem, interior
//! by construction; a few SQP steps from it make the active constraints
//! exactly active and reach the hard-constrained optimum.
//!
//! Each step solves the sparse QP of the linearised dynamics and
//! constraints with the exact Lagrangian Hessian (block diagonal by knot;
//! each block's eigenvalues floored so the QP is convex) by clarabel, and
//! takes an Armijo step on the l1 merit `J + mu (|h|_1 + |c^+|_1)`.

use crate::certify::{fit_multipliers, moved_bounds, MovedBound};
use crate::nlp::{active_rows, max_abs, stationarity_terms, Nlp, Trajectory, Values};
use crate::qp::{solve_qp_full, QpError};
use clarabel::algebra::CscMatrix;
use clarabel::solver::SolverStatus;
use clarabel::solver::SupportedConeT;
use rdv_core::model::NXU;
use rdv_core::problem::Problem;
use rdv_core::solution::rendezvous;
use serde::Serialize;
use std::time::Instant;

/// Settings of the polish.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PolishOptions {
    /// Most SQP iterations.
    pub max_iterations: usize,
    /// Wall-clock budget \[s\]: no new iteration starts after it.
    pub max_time_s: f64,
    /// Converged when the QP step's largest component is below this.
    pub step_tolerance: f64,
    /// Converged when the step's predicted cost change is below this
    /// (relative) on a point feasible to `feasibility_tolerance`.
    pub cost_tolerance: f64,
    /// Largest dynamics gap or scaled violation for those tests.
    pub feasibility_tolerance: f64,
    /// Converged also when the Lagrangian gradient with the QP's multipliers
    /// is below this, relative to the terms that cancel in it, on a feasible point.
    pub stationarity_tolerance: f64,
    /// Smallest eigenvalue a Hessian block keeps (the QP must be convex).
    pub hessian_floor: f64,
    /// Constraints within this (scaled) of their bound get a multiplier in
    /// the first iteration's least-squares estimate.
    pub initial_active_tolerance: f64,
    /// When the start violates a constraint from its first knot on (a
    /// violation the initial state forces), polish the problem with those
    /// bounds moved to the start's values ([`Nlp::forced_relaxation`])
    /// instead of failing on an infeasible QP.
    pub relax_forced: bool,
}

impl Default for PolishOptions {
    fn default() -> Self {
        Self {
            max_iterations: 20,
            max_time_s: 30.0,
            step_tolerance: 1e-8,
            cost_tolerance: 1e-13,
            feasibility_tolerance: 1e-9,
            stationarity_tolerance: 1e-9,
            hessian_floor: 1e-8,
            initial_active_tolerance: 1e-2,
            relax_forced: true,
        }
    }
}

/// How the polish ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PolishStatus {
    /// The SQP step (or its predicted cost change) fell below the tolerance.
    Converged,
    /// The iteration budget ran out.
    MaxIterations,
    /// The time budget ran out.
    TimeLimit,
    /// A QP could not be solved (for example, the linearised constraints are
    /// infeasible when the start violates a constraint it cannot leave).
    QpFailed(String),
    /// No step length decreased the merit.
    LineSearchFailed,
}

impl PolishStatus {
    /// Name as in the summary JSON (`converged`, `max_iterations`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            PolishStatus::Converged => "converged",
            PolishStatus::MaxIterations => "max_iterations",
            PolishStatus::TimeLimit => "time_limit",
            PolishStatus::QpFailed(_) => "qp_failed",
            PolishStatus::LineSearchFailed => "line_search_failed",
        }
    }
}

/// One SQP iteration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PolishIteration {
    /// model.md §6 cost before the step.
    pub cost: f64,
    /// Largest dynamics gap or scaled constraint violation before the step.
    pub infeasibility: f64,
    /// Largest component of the QP step.
    pub step: f64,
    /// Step length taken.
    pub step_length: f64,
    /// Whether the step taken is the second-order correction of the full step.
    pub second_order_correction: bool,
    /// Seconds in the QP.
    pub qp_time_s: f64,
}

/// What the polish did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PolishReport {
    /// How it ended.
    pub status: PolishStatus,
    /// The iterations.
    pub iterations: Vec<PolishIteration>,
    /// Cost of the start and of the result.
    pub cost_before: f64,
    /// Cost of the result.
    pub cost_after: f64,
    /// Relative cost change `(after - before) / before`.
    pub cost_change: f64,
    /// Rendezvous time of the start and of the result \[s after t_m\].
    pub rendezvous_before_s: Option<f64>,
    /// Rendezvous time of the result.
    pub rendezvous_after_s: Option<f64>,
    /// Bounds moved because the start's violation of them is forced.
    pub moved_bounds: Vec<MovedBound>,
    /// The moved bounds' shifts per inequality row (for certifying the result
    /// against the same problem), if any.
    #[serde(skip)]
    pub shifts: Option<Vec<f64>>,
    /// Seconds the polish took.
    pub time_s: f64,
}

/// Polishes `start` by SQP; returns the result (the start itself if no step was taken).
pub fn polish(
    problem: &Problem,
    start: &Trajectory,
    options: &PolishOptions,
) -> (Trajectory, PolishReport) {
    let clock = Instant::now();
    // a budget past any run's length stands for none
    let deadline = clock + std::time::Duration::from_secs_f64(options.max_time_s.clamp(0.0, 1e9));
    let stated = Nlp::new(problem);
    let relaxed = if options.relax_forced {
        stated.forced_relaxation(start, options.feasibility_tolerance)
    } else {
        None
    };
    let nlp = relaxed.unwrap_or(stated);
    let moved = relaxed_rows(&nlp);
    let mut w = nlp.pack(start);
    let mut t = start.clone();
    let mut values = nlp.values(&t);
    let cost_before = values.cost;
    let mut d = nlp.derivatives(&t);
    let loose = active_rows(&values, options.initial_active_tolerance);
    let (mut y_eq, mut y_in) = match fit_multipliers(&nlp, &d, &loose) {
        Ok(y) => (y.dynamics, y.constraints),
        Err(_) => (vec![0.0; nlp.equalities()], vec![0.0; nlp.rows.len()]),
    };
    let mut mu = 0.0f64;
    let mut iterations = Vec::new();
    let mut status = PolishStatus::MaxIterations;
    for _ in 0..options.max_iterations {
        if clock.elapsed().as_secs_f64() > options.max_time_s {
            status = PolishStatus::TimeLimit;
            break;
        }
        let qp_clock = Instant::now();
        let mut qp = build_qp(&nlp, &t, &values, &d, &y_eq, &y_in, options.hessian_floor);
        qp.deadline = deadline;
        let left = qp.time_left();
        let (p, z) = match solve_qp_full(&qp.p, &d.gradient, &qp.a, &qp.b, &qp.cones, left) {
            Ok(s) => s,
            Err(QpError::Unsolved(SolverStatus::MaxTime)) => {
                status = PolishStatus::TimeLimit;
                break;
            }
            Err(why) => {
                status = PolishStatus::QpFailed(why.to_string());
                break;
            }
        };
        let qp_time_s = qp_clock.elapsed().as_secs_f64();
        let me = nlp.equalities();
        let z_eq = z.get(..me).map(<[f64]>::to_vec).unwrap_or_default();
        let z_in = z.get(me..).map(<[f64]>::to_vec).unwrap_or_default();
        let step = max_abs(&p);
        let infeasibility = infeasibility(&values);
        if converged(options, &d, &values, &p, (&z_eq, &z_in), infeasibility) {
            iterations.push(PolishIteration {
                cost: values.cost,
                infeasibility,
                step,
                step_length: 0.0,
                second_order_correction: false,
                qp_time_s,
            });
            status = PolishStatus::Converged;
            break;
        }
        mu = mu.max(2.0 * max_abs(&z) + 1e-6);
        let (accepted, alpha, second_order_correction) =
            merit_line_search(&nlp, &qp, &d, &w, &p, &values, mu);
        iterations.push(PolishIteration {
            cost: values.cost,
            infeasibility,
            step,
            step_length: if accepted.is_some() { alpha } else { 0.0 },
            second_order_correction,
            qp_time_s,
        });
        let Some((nw, nt, nv)) = accepted else {
            status = PolishStatus::LineSearchFailed;
            break;
        };
        w = nw;
        t = nt;
        values = nv;
        d = nlp.derivatives(&t);
        for (y, z) in y_eq.iter_mut().zip(&z_eq) {
            *y += alpha * (z - *y);
        }
        for (y, z) in y_in.iter_mut().zip(&z_in) {
            *y += alpha * (z - *y);
        }
    }
    let report = PolishReport {
        status,
        iterations,
        cost_before,
        cost_after: values.cost,
        cost_change: (values.cost - cost_before) / cost_before.abs().max(f64::MIN_POSITIVE),
        rendezvous_before_s: rendezvous_time(problem, start),
        rendezvous_after_s: rendezvous_time(problem, &t),
        moved_bounds: moved_bounds(&nlp),
        shifts: moved.then(|| nlp.shifts.clone()),
        time_s: clock.elapsed().as_secs_f64(),
    };
    (t, report)
}

/// Whether the SQP has converged at `values` with the QP step `p` and its
/// multipliers `z`: a step too small to matter, or, on a feasible point,
/// one that can no longer change the cost beyond round-off, or a point
/// already stationary with the QP's multipliers.
fn converged(
    options: &PolishOptions,
    d: &crate::nlp::Derivatives,
    values: &Values,
    p: &[f64],
    (z_eq, z_in): (&[f64], &[f64]),
    infeasibility: f64,
) -> bool {
    let predicted = d.gradient.iter().zip(p).map(|(g, s)| g * s).sum::<f64>();
    let kkt = {
        let (r, terms) = stationarity_terms(d, z_eq, z_in);
        max_abs(&r) <= options.stationarity_tolerance * terms.max(f64::MIN_POSITIVE)
    };
    let negligible = (kkt || predicted.abs() <= options.cost_tolerance * (1.0 + values.cost.abs()))
        && infeasibility <= options.feasibility_tolerance;
    max_abs(p) <= options.step_tolerance || negligible
}

/// A trial point of the SQP: variables, trajectory and values.
type Trial = (Vec<f64>, Trajectory, Values);

/// Backtracking on the l1 merit with penalty `mu` along the QP step `p`
/// from `w`: the full step, else once its second-order correction, else
/// halved steps. Returns the accepted point (if any), the step length and
/// whether the correction was taken.
fn merit_line_search(
    nlp: &Nlp,
    qp: &Qp,
    d: &crate::nlp::Derivatives,
    w: &[f64],
    p: &[f64],
    values: &Values,
    mu: f64,
) -> (Option<Trial>, f64, bool) {
    let me = nlp.equalities();
    let merit0 = merit(values, mu);
    let slope =
        d.gradient.iter().zip(p).map(|(g, s)| g * s).sum::<f64>() - mu * violation_sum(values);
    // the allowance of a few ulps of the merit lets round-off-sized steps pass
    let allowance = 1e-14 * merit0.abs();
    let acceptable =
        |v: &Values, alpha: f64| merit(v, mu) <= merit0 + 1e-4 * alpha * slope.min(0.0) + allowance;
    let point = |wt: Vec<f64>| {
        let tt = nlp.unpack(&wt);
        let tv = nlp.values(&tt);
        (wt, tt, tv)
    };
    let full = point(w.iter().zip(p).map(|(a, s)| a + s).collect());
    if acceptable(&full.2, 1.0) {
        return (Some(full), 1.0, false);
    }
    // Maratos: the full step may raise the l1 merit only through the
    // constraints' curvature; correct it once by the QP with the
    // constraints re-linearised at the trial point (same matrices)
    let soc_b = soc_rhs(qp, d, p, &full.2, me);
    let left = qp.time_left();
    if let Ok((q, _)) = solve_qp_full(&qp.p, &d.gradient, &qp.a, &soc_b, &qp.cones, left) {
        let corrected = point(w.iter().zip(&q).map(|(a, s)| a + s).collect());
        if acceptable(&corrected.2, 1.0) {
            return (Some(corrected), 1.0, true);
        }
    }
    let mut alpha = 1.0;
    while alpha > 1e-12 {
        alpha *= 0.5;
        let trial = point(w.iter().zip(p).map(|(a, s)| a + alpha * s).collect());
        if acceptable(&trial.2, alpha) {
            return (Some(trial), alpha, false);
        }
    }
    (None, alpha, false)
}

fn relaxed_rows(nlp: &Nlp) -> bool {
    nlp.shifts.iter().any(|s| *s != 0.0)
}

/// Rendezvous time (model.md §7) of a trajectory \[s after t_m\].
pub fn rendezvous_time(problem: &Problem, t: &Trajectory) -> Option<f64> {
    rendezvous(problem, &t.knots()).map(|r| r.time)
}

/// Right-hand side of the second-order correction: the constraints'
/// values at the trial point `w + p`, re-linearised at `w`:
/// `-(g(w + p) - A p)` for every row `g` of the QP.
fn soc_rhs(qp: &Qp, d: &crate::nlp::Derivatives, p: &[f64], trial: &Values, me: usize) -> Vec<f64> {
    let mut ap = vec![0.0; qp.b.len()];
    for &(r, c, v) in &d.dynamics_jacobian {
        if let (Some(o), Some(pc)) = (ap.get_mut(r), p.get(c)) {
            *o += v * pc;
        }
    }
    for &(r, c, v) in &d.constraint_jacobian {
        if let (Some(o), Some(pc)) = (ap.get_mut(me + r), p.get(c)) {
            *o += v * pc;
        }
    }
    trial
        .dynamics
        .iter()
        .chain(&trial.constraints)
        .zip(&ap)
        .map(|(g, a)| -(g - a))
        .collect()
}

fn violation_sum(v: &Values) -> f64 {
    v.dynamics.iter().map(|h| h.abs()).sum::<f64>()
        + v.constraints.iter().map(|c| c.max(0.0)).sum::<f64>()
}

fn merit(v: &Values, mu: f64) -> f64 {
    let m = v.cost + mu * violation_sum(v);
    if m.is_finite() {
        m
    } else {
        f64::INFINITY
    }
}

/// Largest dynamics gap or scaled constraint violation.
pub fn infeasibility(v: &Values) -> f64 {
    v.dynamics
        .iter()
        .map(|h| h.abs())
        .chain(v.constraints.iter().map(|c| c.max(0.0)))
        .fold(0.0, f64::max)
}

struct Qp {
    p: CscMatrix<f64>,
    a: CscMatrix<f64>,
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
    /// When the polish's budget ends: every solve of this QP stops by then.
    deadline: Instant,
}

impl Qp {
    /// Seconds left of the budget \[s\].
    fn time_left(&self) -> f64 {
        self.deadline
            .saturating_duration_since(Instant::now())
            .as_secs_f64()
    }
}

fn build_qp(
    nlp: &Nlp,
    t: &Trajectory,
    values: &Values,
    d: &crate::nlp::Derivatives,
    y_eq: &[f64],
    y_in: &[f64],
    floor: f64,
) -> Qp {
    let n = nlp.variables();
    let me = nlp.equalities();
    let mi = nlp.rows.len();
    let (mut pr, mut pc, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    for (k, h) in nlp.hessian_blocks(t, y_eq, y_in).iter().enumerate() {
        let idx: Vec<(usize, usize)> = (0..NXU)
            .filter_map(|i| nlp.column(k, i).map(|c| (i, c)))
            .collect();
        let m = nalgebra::DMatrix::from_fn(idx.len(), idx.len(), |r, c| {
            let (a, b) = (idx[r].0, idx[c].0);
            0.5 * (h[(a, b)] + h[(b, a)])
        });
        let convex = convexify(m, floor);
        for (r, &(_, gr)) in idx.iter().enumerate() {
            for (c, &(_, gc)) in idx.iter().enumerate().skip(r) {
                let v = convex[(r, c)];
                if v != 0.0 {
                    pr.push(gr);
                    pc.push(gc);
                    pv.push(v);
                }
            }
        }
    }
    let p = CscMatrix::new_from_triplets(n, n, pr, pc, pv);
    let (mut ar, mut ac, mut av) = (Vec::new(), Vec::new(), Vec::new());
    for &(r, c, v) in &d.dynamics_jacobian {
        ar.push(r);
        ac.push(c);
        av.push(v);
    }
    for &(r, c, v) in &d.constraint_jacobian {
        ar.push(me + r);
        ac.push(c);
        av.push(v);
    }
    let a = CscMatrix::new_from_triplets(me + mi, n, ar, ac, av);
    let b = values
        .dynamics
        .iter()
        .chain(&values.constraints)
        .map(|v| -v)
        .collect();
    Qp {
        p,
        a,
        b,
        cones: vec![
            SupportedConeT::ZeroConeT(me),
            SupportedConeT::NonnegativeConeT(mi),
        ],
        // no budget until the caller sets one
        deadline: Instant::now() + std::time::Duration::from_secs(1_000_000_000),
    }
}

/// The symmetric matrix `m` with its eigenvalues floored at `floor`.
fn convexify(m: nalgebra::DMatrix<f64>, floor: f64) -> nalgebra::DMatrix<f64> {
    let eig = m.clone().symmetric_eigen();
    if eig.eigenvalues.iter().all(|l| *l >= floor) {
        return m;
    }
    let l = eig.eigenvalues.map(|l| l.max(floor));
    &eig.eigenvectors * nalgebra::DMatrix::from_diagonal(&l) * eig.eigenvectors.transpose()
}
