//! An offline certificate of a trajectory for the hard-constrained NLP
//! ([`crate::nlp`]): primal feasibility, first-order optimality with
//! multipliers fitted to the trajectory alone, and second-order sufficiency
//! from the inertia of the KKT matrix (sparse `L B L^T` with Bunch-Kaufman
//! pivoting by `faer`).
//!
//! The certificate uses nothing from the solver that produced the trajectory
//! (no barrier weights, no costates): it can check PRONTO's output, the
//! [`polish`](crate::polish)ed one, or a trajectory read from a log.

pub use crate::inertia::Inertia;
use crate::inertia::{inertia, InertiaError, Ordering, ZERO_PIVOT};
use crate::nlp::{active_rows, stationarity_terms, Derivatives, Entry, Nlp, Trajectory, Values};
use crate::qp::{solve_qp, QpError};
use clarabel::algebra::CscMatrix;
use clarabel::solver::SupportedConeT;
use rdv_core::constraints::{physical_violation, CONSTRAINTS, NC};
use rdv_core::model::{input, state, NU, NX, NXU};
use rdv_core::problem::Problem;
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Instant;

/// Tolerances of the certificate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CertifyOptions {
    /// Largest dynamics gap `|x_{k+1} - F(x_k, u_k)|` and scaled constraint
    /// value `c_j` accepted as feasible.
    pub feasibility_tolerance: f64,
    /// Largest relative stationarity residual accepted (see [`Stationarity::relative`]).
    pub stationarity_tolerance: f64,
    /// A constraint with scaled value `c_j >= -active_tolerance` is active:
    /// it may carry a multiplier.
    pub active_tolerance: f64,
    /// Regularisations `delta` of the KKT matrix's constraint block tried
    /// in turn (see [`SecondOrder`]).
    pub kkt_regularisation: [f64; 5],
}

impl Default for CertifyOptions {
    fn default() -> Self {
        Self {
            feasibility_tolerance: 1e-6,
            stationarity_tolerance: 1e-6,
            active_tolerance: 1e-6,
            kkt_regularisation: [1.0, 1e-2, 1e-4, 1e-6, 1e-8],
        }
    }
}

/// The verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Feasible, stationary, second-order sufficient: a strict local optimum.
    CertifiedLocalOptimum,
    /// Feasible, but a first- or second-order condition is not shown (see `reasons`).
    FeasibleNotCertified,
    /// The dynamics or a constraint is violated beyond tolerance (see `violations`).
    Infeasible,
}

impl Verdict {
    /// Text for people.
    pub fn describe(&self) -> &'static str {
        match self {
            Verdict::CertifiedLocalOptimum => "certified local optimum",
            Verdict::FeasibleNotCertified => "feasible but not certified",
            Verdict::Infeasible => "infeasible",
        }
    }
}

/// A constraint violated beyond tolerance.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Violation {
    /// Constraint name (as in [`CONSTRAINTS`]).
    pub constraint: &'static str,
    /// Unit of `worst`.
    pub unit: &'static str,
    /// Worst violation in that unit.
    pub worst: f64,
    /// Time of the worst violation \[s\].
    pub worst_time_s: f64,
    /// First and last time it is violated \[s\].
    pub first_time_s: f64,
    /// Last time it is violated \[s\].
    pub last_time_s: f64,
    /// Knots where it is violated.
    pub knots: usize,
}

/// First-order (KKT) conditions with least-squares multipliers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stationarity {
    /// `max |grad_w L|` over all variables, Lagrangian units.
    pub residual: f64,
    /// `residual` divided by the largest of `max |grad J|`, `max |J_eq^T y_eq|`
    /// and `max |J_in^T y_in|`: the size of what is left against the size of
    /// the terms that must cancel.
    pub relative: f64,
    /// The variable with the largest residual, e.g. `u2 at t = 51.3 s`.
    pub worst_variable: String,
    /// Active inequality rows (carry a multiplier).
    pub active: usize,
    /// Of which strongly active (multiplier above `1e-6` of the largest).
    pub strongly_active: usize,
    /// Largest inequality multiplier.
    pub largest_multiplier: f64,
    /// Smallest inequality multiplier (>= 0 by construction of the fit).
    pub smallest_multiplier: f64,
    /// `max |y_i c_i|` over the active rows.
    pub complementarity: f64,
}

/// Second-order sufficiency: the inertia of the KKT matrix
/// `[H A^T; A -delta I]` with `H` the Lagrangian Hessian and `A` the Jacobian
/// of the dynamics and the strongly active constraints. Its Schur complement
/// is `H + A^T A / delta`, so the inertia is `(n, m, 0)` exactly when that is
/// positive definite. On the null space of `A` that matrix is `H`, so
/// inertia `(n, m, 0)` at any `delta` proves the reduced Hessian `Z^T H Z`
/// positive definite (second-order sufficiency with strict
/// complementarity); conversely, for `delta` small enough a positive
/// definite reduced Hessian gives that inertia, so a failure is reported
/// only at the smallest `delta` tried.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SecondOrder {
    /// Positive, negative and zero eigenvalues of the KKT matrix, from the
    /// pivot blocks of its `L B L^T` factorisation.
    pub inertia: Option<Inertia>,
    /// The inertia a strict local minimum gives: `(n, m, 0)`.
    pub expected: Inertia,
    /// Whether `inertia == expected`.
    pub passed: bool,
    /// The regularisation of the reported inertia.
    pub delta: f64,
    /// Why the check could not be made, if it could not.
    pub detail: Option<String>,
}

/// The certificate of one trajectory.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Certificate {
    /// The verdict.
    pub verdict: Verdict,
    /// Why not certified (empty when certified).
    pub reasons: Vec<String>,
    /// Bounds moved out for this certificate (empty: the problem as stated).
    pub moved_bounds: Vec<MovedBound>,
    /// model.md §6 cost of the trajectory.
    pub cost: f64,
    /// Largest dynamics gap (state units).
    pub dynamics_gap: f64,
    /// Worst violation of each constraint in its physical unit (0: satisfied).
    pub worst_violation: BTreeMap<&'static str, f64>,
    /// Constraints violated beyond tolerance.
    pub violations: Vec<Violation>,
    /// First-order conditions (absent if the multiplier fit failed).
    pub stationarity: Option<Stationarity>,
    /// Second-order conditions (absent if not reached).
    pub second_order: Option<SecondOrder>,
    /// Tolerances used.
    pub options: CertifyOptions,
    /// Variables, equality rows and inequality rows of the NLP.
    pub size: (usize, usize, usize),
    /// Seconds the certificate took.
    pub time_s: f64,
}

/// Multipliers of the NLP.
#[derive(Clone, Debug, PartialEq)]
pub struct Multipliers {
    /// Of the dynamics rows (`9 N`).
    pub dynamics: Vec<f64>,
    /// Of the inequality rows (0 on inactive rows).
    pub constraints: Vec<f64>,
}

/// Certifies `trajectory` for `problem`'s hard-constrained NLP.
pub fn certify(
    problem: &Problem,
    trajectory: &Trajectory,
    options: &CertifyOptions,
) -> Certificate {
    certify_nlp(&Nlp::new(problem), trajectory, options)
}

/// Certifies `trajectory` against `problem` with the inequality bounds moved
/// by `shifts` (one per row, as a [`PolishReport`](crate::polish::PolishReport) holds them).
pub fn certify_with_shifts(
    problem: &Problem,
    trajectory: &Trajectory,
    shifts: &[f64],
    options: &CertifyOptions,
) -> Certificate {
    let mut nlp = Nlp::new(problem);
    for (s, v) in nlp.shifts.iter_mut().zip(shifts) {
        *s = *v;
    }
    certify_nlp(&nlp, trajectory, options)
}

/// A bound the NLP moved out (see [`Nlp::forced_relaxation`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MovedBound {
    /// Constraint name.
    pub constraint: &'static str,
    /// Knots where its bound is moved.
    pub knots: usize,
    /// First time \[s\].
    pub first_time_s: f64,
    /// Last time \[s\].
    pub last_time_s: f64,
    /// Largest move of the scaled bound (1 = the constraint's full range).
    pub largest_scaled_shift: f64,
}

/// The bounds `nlp` moves, per constraint.
pub fn moved_bounds(nlp: &Nlp) -> Vec<MovedBound> {
    let mut out: Vec<MovedBound> = Vec::new();
    for (row, &shift) in nlp.rows.iter().zip(&nlp.shifts) {
        if shift == 0.0 {
            continue;
        }
        let time = nlp.problem.time(row.knot);
        let name = CONSTRAINTS[row.constraint].name;
        match out.iter_mut().find(|m| m.constraint == name) {
            Some(m) => {
                m.knots += 1;
                m.first_time_s = m.first_time_s.min(time);
                m.last_time_s = m.last_time_s.max(time);
                m.largest_scaled_shift = m.largest_scaled_shift.max(shift);
            }
            None => out.push(MovedBound {
                constraint: name,
                knots: 1,
                first_time_s: time,
                last_time_s: time,
                largest_scaled_shift: shift,
            }),
        }
    }
    out
}

/// Certifies `trajectory` for the NLP `nlp` (possibly with moved bounds).
pub fn certify_nlp(nlp: &Nlp, trajectory: &Trajectory, options: &CertifyOptions) -> Certificate {
    let start = Instant::now();
    let values = nlp.values(trajectory);
    let mut reasons = Vec::new();
    let dynamics_gap = rdv_core::solution::max_abs(values.dynamics.iter().copied());
    let (worst_violation, violations) = violations(nlp, trajectory, &values, options);
    // NaN gaps fail both tests
    let gap_ok = dynamics_gap <= options.feasibility_tolerance;
    let feasible = gap_ok && violations.is_empty();
    if !gap_ok {
        reasons.push(format!(
            "dynamics gap {dynamics_gap:.3e} above {:.0e}",
            options.feasibility_tolerance
        ));
    }
    for v in &violations {
        reasons.push(format!(
            "{} violated by {:.4} {} at t = {:.2} s (from {:.2} to {:.2} s, {} knots)",
            v.constraint, v.worst, v.unit, v.worst_time_s, v.first_time_s, v.last_time_s, v.knots
        ));
    }
    let size = (nlp.variables(), nlp.equalities(), nlp.rows.len());
    let mut cert = Certificate {
        verdict: Verdict::Infeasible,
        moved_bounds: moved_bounds(nlp),
        reasons,
        cost: values.cost,
        dynamics_gap,
        worst_violation,
        violations,
        stationarity: None,
        second_order: None,
        options: *options,
        size,
        time_s: 0.0,
    };
    if !feasible {
        cert.time_s = start.elapsed().as_secs_f64();
        return cert;
    }
    let d = nlp.derivatives(trajectory);
    let active = active_rows(&values, options.active_tolerance);
    match fit_multipliers(nlp, &d, &active) {
        Err(why) => cert.reasons.push(format!("multiplier fit failed: {why}")),
        Ok(y) => {
            let st = stationarity(nlp, &d, &values, &y, &active);
            let ok1 = st.relative <= options.stationarity_tolerance;
            if !ok1 {
                cert.reasons.push(format!(
                    "not stationary: relative residual {:.2e} above {:.0e} (largest at {})",
                    st.relative, options.stationarity_tolerance, st.worst_variable
                ));
            }
            let so = second_order(nlp, trajectory, &d, &y, st.largest_multiplier, options);
            if !so.passed {
                cert.reasons.push(match (&so.inertia, &so.detail) {
                    (_, Some(why)) => format!("second-order check not made: {why}"),
                    (Some(i), None) => format!(
                        "second-order check failed: KKT inertia ({}, {}, {}) against ({}, {}, 0): the reduced Hessian is not positive definite",
                        i.positive, i.negative, i.zero, so.expected.positive, so.expected.negative
                    ),
                    (None, None) => "second-order check failed".to_string(),
                });
            }
            if ok1 && so.passed {
                cert.verdict = Verdict::CertifiedLocalOptimum;
            } else {
                cert.verdict = Verdict::FeasibleNotCertified;
            }
            cert.stationarity = Some(st);
            cert.second_order = Some(so);
        }
    }
    if cert.verdict == Verdict::Infeasible {
        cert.verdict = Verdict::FeasibleNotCertified;
    }
    cert.time_s = start.elapsed().as_secs_f64();
    cert
}

fn violations(
    nlp: &Nlp,
    t: &Trajectory,
    values: &Values,
    options: &CertifyOptions,
) -> (BTreeMap<&'static str, f64>, Vec<Violation>) {
    let p = nlp.problem;
    let mut worst = [0.0f64; NC];
    let mut found: [Option<Violation>; NC] = Default::default();
    for (r, row) in nlp.rows.iter().enumerate() {
        let c = values.constraints.get(r).copied().unwrap_or(f64::NAN);
        let (Some(x), u) = (t.x.get(row.knot), t.u.get(row.knot).or(t.u.last())) else {
            continue;
        };
        let u: [f64; NU] = u.copied().map(Into::into).unwrap_or([0.0; NU]);
        let phys = physical_violation(&p.model, &p.limits, &(*x).into(), &u);
        let j = row.constraint;
        let v = phys.get(j).copied().unwrap_or(f64::NAN);
        if let Some(w) = worst.get_mut(j) {
            if v > *w || v.is_nan() {
                *w = v;
            }
        }
        if c > options.feasibility_tolerance || c.is_nan() {
            let time = p.time(row.knot);
            let info = CONSTRAINTS[j];
            let slot = &mut found[j];
            match slot {
                None => {
                    *slot = Some(Violation {
                        constraint: info.name,
                        unit: info.unit,
                        worst: v,
                        worst_time_s: time,
                        first_time_s: time,
                        last_time_s: time,
                        knots: 1,
                    })
                }
                Some(s) => {
                    s.knots += 1;
                    s.last_time_s = time;
                    if v > s.worst || v.is_nan() {
                        s.worst = v;
                        s.worst_time_s = time;
                    }
                }
            }
        }
    }
    (
        CONSTRAINTS.iter().map(|i| i.name).zip(worst).collect(),
        found.into_iter().flatten().collect(),
    )
}

/// Least-squares multipliers: `min |grad J + J_eq^T y_eq + J_A^T y_A|^2`
/// over `y_eq` free and `y_A >= 0` on the `active` rows, as a convex QP
/// solved by clarabel (variables `(y_eq, y_A, r)`, `r` the residual).
pub fn fit_multipliers(
    nlp: &Nlp,
    d: &Derivatives,
    active: &[usize],
) -> Result<Multipliers, QpError> {
    let n = nlp.variables();
    let me = nlp.equalities();
    let na = active.len();
    let nv = me + na + n;
    // rows 0..n: r - J_eq^T y_eq - J_A^T y_A = g; rows n..n+na: -y_A <= 0
    let (mut ri, mut ci, mut vi) = (Vec::new(), Vec::new(), Vec::new());
    for &(r, c, v) in &d.dynamics_jacobian {
        ri.push(c);
        ci.push(r);
        vi.push(-v);
    }
    for (a, c, v) in restrict_rows(&d.constraint_jacobian, active, nlp.rows.len()) {
        ri.push(c);
        ci.push(me + a);
        vi.push(-v);
    }
    for i in 0..n {
        ri.push(i);
        ci.push(me + na + i);
        vi.push(1.0);
    }
    for a in 0..na {
        ri.push(n + a);
        ci.push(me + a);
        vi.push(-1.0);
    }
    let a_mat = CscMatrix::new_from_triplets(n + na, nv, ri, ci, vi);
    let p_mat = CscMatrix::new_from_triplets(
        nv,
        nv,
        (me + na..nv).collect(),
        (me + na..nv).collect(),
        vec![1.0; n],
    );
    let q = vec![0.0; nv];
    let mut b = d.gradient.clone();
    b.extend(std::iter::repeat_n(0.0, na));
    let cones = [
        SupportedConeT::ZeroConeT(n),
        SupportedConeT::NonnegativeConeT(na),
    ];
    let cones: Vec<_> = cones
        .into_iter()
        .filter(|c| !matches!(c, SupportedConeT::NonnegativeConeT(0)))
        .collect();
    let sol = solve_qp(&p_mat, &q, &a_mat, &b, &cones)?;
    let mut y_in = vec![0.0; nlp.rows.len()];
    for (a, &r) in active.iter().enumerate() {
        if let (Some(y), Some(v)) = (y_in.get_mut(r), sol.get(me + a)) {
            *y = v.max(0.0);
        }
    }
    Ok(Multipliers {
        dynamics: sol.get(..me).map(<[f64]>::to_vec).unwrap_or_default(),
        constraints: y_in,
    })
}

/// The entries of `m` (with `rows` rows) on the selected rows, each row
/// renumbered by its position in `selected`.
fn restrict_rows(m: &[Entry], selected: &[usize], rows: usize) -> Vec<Entry> {
    let mut slot = vec![None; rows];
    for (a, &r) in selected.iter().enumerate() {
        if let Some(s) = slot.get_mut(r) {
            *s = Some(a);
        }
    }
    m.iter()
        .filter_map(|&(r, c, v)| slot.get(r).copied().flatten().map(|a| (a, c, v)))
        .collect()
}

/// Scales each row of the matrix given by its entries `(row, column,
/// value)` to unit 2-norm (a zero row stays zero): the same null space, and
/// one `delta` that means the same for every row of the KKT matrix.
fn normalise_rows(entries: &mut [Entry], rows: usize) {
    let mut norm = vec![0.0f64; rows];
    for &(r, _, v) in entries.iter() {
        if let Some(n) = norm.get_mut(r) {
            *n = n.hypot(v);
        }
    }
    for (r, _, v) in entries.iter_mut() {
        if let Some(&n) = norm.get(*r) {
            if n > 0.0 {
                *v /= n;
            }
        }
    }
}

fn stationarity(
    nlp: &Nlp,
    d: &Derivatives,
    values: &Values,
    y: &Multipliers,
    active: &[usize],
) -> Stationarity {
    let (r, scale) = stationarity_terms(d, &y.dynamics, &y.constraints);
    let (worst, residual) = r.iter().enumerate().fold((0, 0.0f64), |(wi, wv), (i, v)| {
        if v.abs() > wv {
            (i, v.abs())
        } else {
            (wi, wv)
        }
    });
    let largest = active
        .iter()
        .filter_map(|&i| y.constraints.get(i))
        .fold(0.0f64, |m, v| m.max(*v));
    let smallest = active
        .iter()
        .filter_map(|&i| y.constraints.get(i))
        .fold(f64::INFINITY, |m, v| m.min(*v));
    let strong = active
        .iter()
        .filter(|&&i| {
            y.constraints
                .get(i)
                .is_some_and(|v| *v > strong_threshold(largest))
        })
        .count();
    let complementarity = active
        .iter()
        .filter_map(|&i| Some(y.constraints.get(i)? * values.constraints.get(i)?.abs()))
        .fold(0.0f64, f64::max);
    Stationarity {
        residual,
        relative: if scale > 0.0 {
            residual / scale
        } else {
            residual
        },
        worst_variable: variable_name(nlp, worst),
        active: active.len(),
        strongly_active: strong,
        largest_multiplier: largest,
        smallest_multiplier: if active.is_empty() { 0.0 } else { smallest },
        complementarity,
    }
}

fn strong_threshold(largest: f64) -> f64 {
    1e-6 * largest.max(1e-12)
}

/// `u2 at t = 51.30 s` for a variable index.
pub fn variable_name(nlp: &Nlp, i: usize) -> String {
    let knot = (i + NX) / NXU;
    let local = (i + NX) % NXU;
    let name = if local < NX {
        state::NAMES.get(local).copied().unwrap_or("?")
    } else {
        input::NAMES.get(local - NX).copied().unwrap_or("?")
    };
    format!("{name} at t = {:.2} s", nlp.problem.time(knot))
}

fn second_order(
    nlp: &Nlp,
    t: &Trajectory,
    d: &Derivatives,
    y: &Multipliers,
    largest: f64,
    options: &CertifyOptions,
) -> SecondOrder {
    let n = nlp.variables();
    let me = nlp.equalities();
    let strong: Vec<usize> = y
        .constraints
        .iter()
        .enumerate()
        .filter(|(_, v)| **v > strong_threshold(largest))
        .map(|(i, _)| i)
        .collect();
    let m = me + strong.len();
    let expected = Inertia {
        positive: n,
        negative: m,
        zero: 0,
    };
    let mut upper = kkt_matrix(nlp, t, d, y, &strong);
    let first_multiplier = upper.len() - m;
    // A pass is a proof at any delta (on the null space of A the Schur
    // complement is H itself); a failure, or an inaccurate factorisation,
    // may be delta's, so smaller ones are tried in turn.
    let mut last = Err(InertiaError::NotTried);
    let mut used = 0.0;
    for &delta in &options.kkt_regularisation {
        for e in upper.iter_mut().skip(first_multiplier) {
            e.2 = -delta;
        }
        used = delta;
        last = inertia(
            n + m,
            &upper,
            ZERO_PIVOT,
            Ordering::Stagewise { variables: n },
        );
        if matches!(&last, Ok(i) if *i == expected) {
            break;
        }
    }
    match last {
        Ok(i) => SecondOrder {
            inertia: Some(i),
            expected,
            passed: i == expected,
            delta: used,
            detail: None,
        },
        Err(why) => SecondOrder {
            inertia: None,
            expected,
            passed: false,
            delta: used,
            detail: Some(why.to_string()),
        },
    }
}

/// The upper triangle of the KKT matrix `[H A^T; A 0]` for
/// [`SecondOrder`]: the Lagrangian Hessian `H`, the rows of `A` (dynamics,
/// then the `strong` constraints) scaled to unit norm, and the `m` diagonal
/// entries of the constraint block last (zero, for `-delta` to be set).
fn kkt_matrix(
    nlp: &Nlp,
    t: &Trajectory,
    d: &Derivatives,
    y: &Multipliers,
    strong: &[usize],
) -> Vec<Entry> {
    let n = nlp.variables();
    let me = nlp.equalities();
    let m = me + strong.len();
    let blocks = nlp.hessian_blocks(t, &y.dynamics, &y.constraints);
    let mut hessian: Vec<Entry> = Vec::new();
    for (k, h) in blocks.iter().enumerate() {
        for r in 0..NXU {
            for c in r..NXU {
                if let (Some(gr), Some(gc)) = (nlp.column(k, r), nlp.column(k, c)) {
                    if h[(r, c)] != 0.0 || gr == gc {
                        hessian.push((gr, gc, h[(r, c)]));
                    }
                }
            }
        }
    }
    let mut jacobian = d.dynamics_jacobian.clone();
    jacobian.extend(
        restrict_rows(&d.constraint_jacobian, strong, nlp.rows.len())
            .into_iter()
            .map(|(a, c, v)| (me + a, c, v)),
    );
    normalise_rows(&mut jacobian, m);
    let mut upper = hessian;
    upper.extend(jacobian.iter().map(|&(r, c, v)| (c, n + r, v)));
    upper.extend((n..n + m).map(|i| (i, i, 0.0)));
    upper
}
