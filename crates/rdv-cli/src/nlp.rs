//! The full-horizon discretised NLP of model.md §6 and 9 with the constraints
//! hard (model.md §5): what `certify` checks a trajectory
//! against and `polish` solves by SQP.
//!
//! Variables `w = (u_0, x_1, u_1, ..., x_{N-1}, u_{N-1}, x_N)` (`x_0` is
//! given), `13 N` of them; equality constraints `h_k = x_{k+1} - F(x_k, u_k)`
//! (the RK4 step, solver.md), `9 N` rows; inequality constraints the scaled
//! `c_j(x_k, u_k) <= 0` at the knots where they apply (model.md §5). The
//! Lagrangian is `L = J + y_eq^T h + y_in^T c`, `y_in >= 0`.
//!
//! Everything is evaluated with rdv-core's own formulas (the generic
//! [`Problem::tracking`], [`scaled`] and RK4 step with automatic
//! differentiation), so the NLP is exactly the problem PRONTO solves, minus
//! the barrier.

use rdv_core::ad::{Dual, Dual2};
use rdv_core::constraints::{scaled, CONSTRAINTS};
use rdv_core::desired::CurveCursor;
use rdv_core::model::{NU, NX, NXU};
use rdv_core::problem::Problem;
use rdv_core::pronto::Knot;
use rdv_core::rk4::{step, step_hessian, step_jacobian, HessXU, Input, State};

/// A state-input sequence: `N + 1` states and `N` inputs.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// States `x_0 ..= x_N` (model.md §4 order).
    pub x: Vec<State>,
    /// Inputs `u_0 .. u_{N-1}` (model.md §4 order).
    pub u: Vec<Input>,
}

impl Trajectory {
    /// From per-knot arrays as a [`Solution`](crate::solve::Solution) stores
    /// them (one input per knot; the last is ignored).
    pub fn from_arrays(x: &[[f64; NX]], u: &[[f64; NU]]) -> Self {
        let n = x.len().saturating_sub(1);
        Self {
            x: x.iter().map(|v| State::from(*v)).collect(),
            u: u.iter().take(n).map(|v| Input::from(*v)).collect(),
        }
    }

    /// The trajectory as solver knots (for rdv-core's reports).
    pub fn knots(&self) -> Vec<Knot> {
        self.x
            .iter()
            .enumerate()
            .map(|(k, x)| {
                let mut knot = Knot::default();
                knot.plan.x = *x;
                knot.plan.u = self.u.get(k).or(self.u.last()).copied().unwrap_or_default();
                knot
            })
            .collect()
    }

    /// Per-knot arrays (the last knot repeats the previous input).
    pub fn to_arrays(&self) -> (Vec<[f64; NX]>, Vec<[f64; NU]>) {
        let x = self.x.iter().map(|v| (*v).into()).collect();
        let mut u: Vec<[f64; NU]> = self.u.iter().map(|v| (*v).into()).collect();
        if let Some(last) = u.last().copied() {
            u.push(last);
        }
        (x, u)
    }
}

/// One inequality row: constraint `constraint` (index into [`CONSTRAINTS`]) at knot `knot`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Row {
    /// Knot.
    pub knot: usize,
    /// Scalar constraint.
    pub constraint: usize,
}

/// A sparse matrix entry `(row, column, value)`.
pub type Entry = (usize, usize, f64);

/// Values of the NLP functions at a trajectory (constraint values net of
/// their bound shifts: feasible means `<= 0`).
#[derive(Clone, Debug, PartialEq)]
pub struct Values {
    /// model.md §6 objective `J` (barrier excluded).
    pub cost: f64,
    /// Dynamics residuals `h`, `9 N` (row `9 k + i`: component `i` of `h_k`).
    pub dynamics: Vec<f64>,
    /// Scaled constraint values `c`, one per [`Nlp::rows`] entry.
    pub constraints: Vec<f64>,
}

/// First derivatives of the NLP functions (sparse Jacobians as entries).
#[derive(Clone, Debug, PartialEq)]
pub struct Derivatives {
    /// Gradient of `J` over the variables.
    pub gradient: Vec<f64>,
    /// Jacobian of `h`.
    pub dynamics_jacobian: Vec<Entry>,
    /// Jacobian of `c`.
    pub constraint_jacobian: Vec<Entry>,
}

/// The discretised NLP of one problem.
#[derive(Clone, Debug)]
pub struct Nlp<'p> {
    /// The problem (grid, weights, desired curve, limits).
    pub problem: &'p Problem,
    /// Inequality rows, knot by knot.
    pub rows: Vec<Row>,
    /// Bound shifts per row: the NLP's inequality is `c_j <= shift` (all 0
    /// for the problem as stated; see [`Nlp::forced_relaxation`]).
    pub shifts: Vec<f64>,
    /// Index of knot `k`'s first row in [`Nlp::rows`] (length `N + 2`).
    row_start: Vec<usize>,
    desired: Vec<(State, Input)>,
}

impl<'p> Nlp<'p> {
    /// The NLP of `problem`.
    pub fn new(problem: &'p Problem) -> Self {
        let mut rows = Vec::new();
        let mut row_start = Vec::with_capacity(problem.knots() + 1);
        for k in 0..problem.knots() {
            row_start.push(rows.len());
            let kind = problem.kind(k);
            for (j, info) in CONSTRAINTS.iter().enumerate() {
                if kind.applies(info.involves_input) {
                    rows.push(Row {
                        knot: k,
                        constraint: j,
                    });
                }
            }
        }
        row_start.push(rows.len());
        // in knot order, as the solver sweeps them (the same bits)
        let mut cursor = CurveCursor::default();
        let desired = (0..problem.knots())
            .map(|k| problem.desired_from(&mut cursor, problem.time(k)))
            .collect();
        Self {
            problem,
            shifts: vec![0.0; rows.len()],
            rows,
            row_start,
            desired,
        }
    }

    /// The NLP with the bounds moved out where `t` violates a constraint
    /// from the first knot it applies at onwards, without a break: a
    /// violation the given initial state forces (turn90's airspeed, model.md §5),
    /// which no trajectory can avoid. Each such row's bound moves to `t`'s
    /// own value there, so `t` is feasible for the result and an optimum of
    /// it is the best trajectory that violates no more than `t` does.
    /// `None` when `t` has no such violation.
    pub fn forced_relaxation(&self, t: &Trajectory, tolerance: f64) -> Option<Nlp<'p>> {
        let values = self.values(t);
        let mut shifts = self.shifts.clone();
        let mut any = false;
        for j in 0..CONSTRAINTS.len() {
            // this constraint's rows in knot order; the run starts at its first row
            for r in (0..self.rows.len())
                .filter(|&r| self.rows.get(r).is_some_and(|row| row.constraint == j))
            {
                let c = values.constraints.get(r).copied().unwrap_or(f64::NAN);
                let limit = self.shifts.get(r).copied().unwrap_or(0.0);
                if c > limit + tolerance {
                    if let Some(s) = shifts.get_mut(r) {
                        *s = c;
                        any = true;
                    }
                } else {
                    break;
                }
            }
        }
        any.then(|| Nlp {
            shifts,
            ..self.clone()
        })
    }

    /// Number of steps `N`.
    pub fn steps(&self) -> usize {
        self.problem.steps
    }

    /// Number of variables `13 N`.
    pub fn variables(&self) -> usize {
        NXU * self.steps()
    }

    /// Number of equality rows `9 N`.
    pub fn equalities(&self) -> usize {
        NX * self.steps()
    }

    /// Offset of `x_k` in the variables (`None` for the given `x_0`).
    pub fn x_offset(&self, k: usize) -> Option<usize> {
        (k >= 1 && k <= self.steps()).then(|| NXU * k - NX)
    }

    /// Offset of `u_k` in the variables (`None` for `k = N`).
    pub fn u_offset(&self, k: usize) -> Option<usize> {
        (k < self.steps()).then(|| NXU * k)
    }

    /// Rows of knot `k` in [`Nlp::rows`].
    pub fn knot_rows(&self, k: usize) -> core::ops::Range<usize> {
        let a = self.row_start.get(k).copied().unwrap_or(0);
        let b = self.row_start.get(k + 1).copied().unwrap_or(a);
        a..b
    }

    /// Variable index of coordinate `i` of the stacked `(x_k, u_k)`, if it is a variable.
    pub fn column(&self, k: usize, i: usize) -> Option<usize> {
        if i < NX {
            self.x_offset(k).map(|o| o + i)
        } else {
            self.u_offset(k).map(|o| o + i - NX)
        }
    }

    /// The trajectory with variables `w` (and the problem's `x_0`).
    pub fn unpack(&self, w: &[f64]) -> Trajectory {
        let n = self.steps();
        let get = |i: usize| w.get(i).copied().unwrap_or(f64::NAN);
        let x = (0..=n)
            .map(|k| match self.x_offset(k) {
                Some(o) => State::from_fn(|i, _| get(o + i)),
                None => self.problem.x0,
            })
            .collect();
        let u = (0..n)
            .map(|k| Input::from_fn(|i, _| get(NXU * k + i)))
            .collect();
        Trajectory { x, u }
    }

    /// The variables of trajectory `t`.
    pub fn pack(&self, t: &Trajectory) -> Vec<f64> {
        let mut w = vec![0.0; self.variables()];
        for k in 0..=self.steps() {
            for i in 0..NXU {
                if let (Some(c), Some(v)) = (self.column(k, i), knot_value(t, k, i)) {
                    if let Some(slot) = w.get_mut(c) {
                        *slot = v;
                    }
                }
            }
        }
        w
    }

    fn knot(&self, t: &Trajectory, k: usize) -> ([f64; NX], [f64; NU]) {
        let x = t.x.get(k).copied().unwrap_or(State::repeat(f64::NAN));
        // the terminal knot has no input; its state constraints ignore it
        let u = t.u.get(k).or(t.u.last()).copied().unwrap_or(Input::zeros());
        (x.into(), u.into())
    }

    fn desired_at(&self, k: usize) -> (State, Input) {
        self.desired
            .get(k)
            .copied()
            .unwrap_or((State::zeros(), Input::zeros()))
    }

    /// Cost, dynamics residuals and constraint values.
    pub fn values(&self, t: &Trajectory) -> Values {
        let p = self.problem;
        let mut cost = 0.0;
        let mut dynamics = Vec::with_capacity(self.equalities());
        let mut constraints = Vec::with_capacity(self.rows.len());
        for k in 0..=self.steps() {
            let (x, u) = self.knot(t, k);
            let (xd, ud) = self.desired_at(k);
            cost += p.tracking(p.kind(k), &x, &u, &xd, &ud);
            let c = scaled(&p.model, &p.limits, &x, &u);
            for r in self.knot_rows(k) {
                if let Some(row) = self.rows.get(r) {
                    let shift = self.shifts.get(r).copied().unwrap_or(0.0);
                    constraints.push(c.get(row.constraint).copied().unwrap_or(f64::NAN) - shift);
                }
            }
            if k < self.steps() {
                let f = step(&p.model, &x.into(), &u.into(), p.dt);
                let next = t.x.get(k + 1).copied().unwrap_or(State::repeat(f64::NAN));
                dynamics.extend((next - f).iter());
            }
        }
        Values {
            cost,
            dynamics,
            constraints,
        }
    }

    /// Gradient of the cost and the Jacobians of `h` and `c`.
    pub fn derivatives(&self, t: &Trajectory) -> Derivatives {
        let p = self.problem;
        let mut gradient = vec![0.0; self.variables()];
        let mut dynamics_jacobian = Vec::with_capacity(self.equalities() * (1 + NXU));
        let mut constraint_jacobian = Vec::new();
        for k in 0..=self.steps() {
            let (x, u) = self.knot(t, k);
            let (xd, ud) = self.desired_at(k);
            let (xs, us) = seed(&x, &u, Dual::<NXU>::var);
            let l = p.tracking(p.kind(k), &xs, &us, &xd, &ud);
            for (i, g) in l.g.iter().enumerate() {
                if let Some(slot) = self.column(k, i).and_then(|c| gradient.get_mut(c)) {
                    *slot += g;
                }
            }
            let c = scaled(&p.model, &p.limits, &xs, &us);
            for r in self.knot_rows(k) {
                if let Some(cj) = self.rows.get(r).and_then(|row| c.get(row.constraint)) {
                    for (i, g) in cj.g.iter().enumerate() {
                        if let (Some(col), true) = (self.column(k, i), *g != 0.0) {
                            constraint_jacobian.push((r, col, *g));
                        }
                    }
                }
            }
            if k < self.steps() {
                let (_, a, b) = step_jacobian(&p.model, &x.into(), &u.into(), p.dt);
                for i in 0..NX {
                    let row = NX * k + i;
                    if let Some(o) = self.x_offset(k + 1) {
                        dynamics_jacobian.push((row, o + i, 1.0));
                    }
                    for j in 0..NXU {
                        let v = if j < NX { a[(i, j)] } else { b[(i, j - NX)] };
                        if let (Some(col), true) = (self.column(k, j), v != 0.0) {
                            dynamics_jacobian.push((row, col, -v));
                        }
                    }
                }
            }
        }
        Derivatives {
            gradient,
            dynamics_jacobian,
            constraint_jacobian,
        }
    }

    /// The Hessian of the Lagrangian over `(x_k, u_k)` at each knot `k = 0 ..= N`
    /// (the Lagrangian is separable by knot, so the Hessian is block
    /// diagonal), for multipliers `y_eq` (`9 N`) and `y_in` (one per row).
    /// Entries of fixed coordinates (`x_0`, `u_N`) are present but are not variables.
    pub fn hessian_blocks(&self, t: &Trajectory, y_eq: &[f64], y_in: &[f64]) -> Vec<HessXU> {
        let p = self.problem;
        (0..=self.steps())
            .map(|k| {
                let (x, u) = self.knot(t, k);
                let (xd, ud) = self.desired_at(k);
                let (xs, us) = seed(&x, &u, Dual2::<NXU>::var);
                let mut acc = p.tracking(p.kind(k), &xs, &us, &xd, &ud);
                let c = scaled(&p.model, &p.limits, &xs, &us);
                for r in self.knot_rows(k) {
                    if let (Some(row), Some(&y)) = (self.rows.get(r), y_in.get(r)) {
                        if y != 0.0 {
                            if let Some(cj) = c.get(row.constraint) {
                                acc = acc + *cj * y;
                            }
                        }
                    }
                }
                let mut h = HessXU::from_fn(|r, c| acc.hess(r, c));
                if k < self.steps() {
                    // h_k = x_{k+1} - F: its curvature is -sum_i y_i d2F_i
                    let lambda =
                        State::from_fn(|i, _| -y_eq.get(NX * k + i).copied().unwrap_or(0.0));
                    let (_, _, _, hf) = step_hessian(&p.model, &x.into(), &u.into(), p.dt, &lambda);
                    h += hf;
                }
                h
            })
            .collect()
    }

    /// `grad J + J_eq^T y_eq + J_in^T y_in`: the gradient of the Lagrangian.
    pub fn lagrangian_gradient(&self, d: &Derivatives, y_eq: &[f64], y_in: &[f64]) -> Vec<f64> {
        let mut r = d.gradient.clone();
        add_transpose_product(&mut r, &d.dynamics_jacobian, y_eq);
        add_transpose_product(&mut r, &d.constraint_jacobian, y_in);
        r
    }
}

/// The gradient of the Lagrangian and the size of the terms that cancel in
/// it: the largest of `max |grad J|`, `max |J_eq^T y_eq|`, `max |J_in^T y_in|`
/// (the scale a relative stationarity residual is measured against).
pub fn stationarity_terms(d: &Derivatives, y_eq: &[f64], y_in: &[f64]) -> (Vec<f64>, f64) {
    let n = d.gradient.len();
    let mut eq_term = vec![0.0; n];
    add_transpose_product(&mut eq_term, &d.dynamics_jacobian, y_eq);
    let mut in_term = vec![0.0; n];
    add_transpose_product(&mut in_term, &d.constraint_jacobian, y_in);
    let scale = max_abs(&d.gradient)
        .max(max_abs(&eq_term))
        .max(max_abs(&in_term));
    let r = d
        .gradient
        .iter()
        .zip(&eq_term)
        .zip(&in_term)
        .map(|((g, e), i)| g + e + i)
        .collect();
    (r, scale)
}

/// `max |v_i|` (0 for an empty `v`, NaN if any `v_i` is NaN, so that a
/// failed solve never passes a test of its residual).
pub fn max_abs(v: &[f64]) -> f64 {
    rdv_core::solution::max_abs(v.iter().copied())
}

/// The inequality rows with `c >= -tolerance`: those that may carry a multiplier.
pub fn active_rows(values: &Values, tolerance: f64) -> Vec<usize> {
    values
        .constraints
        .iter()
        .enumerate()
        .filter(|(_, c)| **c >= -tolerance)
        .map(|(i, _)| i)
        .collect()
}

/// `out += M^T y` for a sparse `M` given by entries.
pub fn add_transpose_product(out: &mut [f64], m: &[Entry], y: &[f64]) {
    for &(r, c, v) in m {
        if let (Some(o), Some(yr)) = (out.get_mut(c), y.get(r)) {
            *o += v * yr;
        }
    }
}

fn knot_value(t: &Trajectory, k: usize, i: usize) -> Option<f64> {
    if i < NX {
        t.x.get(k).map(|x| x[i])
    } else {
        t.u.get(k).map(|u| u[i - NX])
    }
}

fn seed<S>(x: &[f64; NX], u: &[f64; NU], var: impl Fn(f64, usize) -> S) -> ([S; NX], [S; NU]) {
    (
        core::array::from_fn(|i| var(x[i], i)),
        core::array::from_fn(|i| var(u[i], NX + i)),
    )
}
