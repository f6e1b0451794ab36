//! The projection-operator Newton method (PRONTO, Hauser 2002) in its
//! discrete-time form with the relaxed-barrier continuation of Hauser and
//! Saccon 2006 (SPEC 9).
//!
//! Types follow the problem / settings / workspace / result split:
//! the problem ([`crate::problem::Problem`]) defines what is solved, [`Settings`]
//! how, [`Workspace`] holds all memory (provided by the caller, sized by the
//! number of knots), and [`Outcome`] reports the result; the trajectory
//! itself stays in the workspace. The solver never allocates, never panics,
//! and always returns a [`Status`].
#![deny(clippy::indexing_slicing)]

use crate::constraints::{scaled, CONSTRAINTS, NC};
use crate::initial::{initial_inputs, roll};
use crate::model::{Model, NU, NX, NXU};
use crate::problem::{InputError, KnotKind, Problem, Relaxation, StageParams};
use crate::rk4::{step, step_hessian, step_jacobian, HessXU, Input, JacU, JacX, State};
use crate::wind::Wind;
use core::sync::atomic::{AtomicBool, Ordering};
use nalgebra::{SMatrix, SVector};

/// A `4 x 9` gain.
pub type Gain = SMatrix<f64, NU, NX>;

/// Which second derivatives a second-order search direction uses (SPEC 9,
/// step 3). Every level keeps the tracking cost's Hessian and the barrier's
/// Gauss-Newton term `beta'' grad z grad z^T`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Curvature {
    /// Nothing more: every direction is first-order (Gauss-Newton).
    None,
    /// Plus the constraints' curvature `beta' hess z`: the exact Hessian of
    /// each knot's cost. Measured to recover all of Newton's iteration
    /// savings on the straight scenario at about a third of its cost per
    /// iteration (the RK4 Hessian is the expensive part).
    Cost,
    /// Plus the costate-weighted RK4 Hessian `sum_i lambda_i hess F_i`:
    /// PRONTO's Newton direction, quadratically convergent.
    Full,
}

/// Solver settings (SPEC 9). Defaults serve both scenarios and every `k_aggr`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Iteration budget (Newton iterations over all stages).
    pub max_iterations: usize,
    /// Wall-clock budget \[s\], read through [`Environment::now`]; infinite: none.
    pub max_time: f64,
    /// Stop the last stage when the Newton decrement `-Dh zeta` is below
    /// `tolerance * max(1, |h|)`.
    pub tolerance: f64,
    /// The same, for the intermediate stages (they only need to bring the
    /// trajectory near the next stage's solution; 3e-2 measured 2 to 4
    /// iterations fewer than 1e-2 on straight at k_aggr 0 to 0.5, the same
    /// elsewhere).
    pub stage_tolerance: f64,
    /// The same, for every stage of the feasibility phase (its result sets
    /// how far the forced constraints' bounds move), and for an
    /// intermediate stage whose trajectory still violates a constraint.
    pub feasibility_tolerance: f64,
    /// Armijo sufficient-decrease constant `c`.
    pub armijo_c: f64,
    /// Armijo backtracking factor `beta`.
    pub armijo_beta: f64,
    /// Most backtracks per line search.
    pub max_backtracks: usize,
    /// Initial barrier weight `eps0`.
    pub eps_initial: f64,
    /// Final barrier weight.
    pub eps_final: f64,
    /// Barrier weight reduction per stage.
    pub eps_factor: f64,
    /// Initial relaxation `delta0`.
    pub delta_initial: f64,
    /// Relaxation reduction per stage.
    pub delta_factor: f64,
    /// Margin reshaping steepness `kappa` (docking constraint).
    pub kappa: f64,
    /// Largest pull `rho` of a violated constraint (elastic barrier), per
    /// unit of scaled violation and second; see [`StageParams`].
    pub violation_weight: f64,
    /// Tracking-cost multiplier in the feasibility phase (see [`solve`]).
    pub feasibility_tracking_scale: f64,
    /// Final barrier weight of the feasibility phase.
    pub feasibility_eps_final: f64,
    /// Most extra stages at the final `eps` that shrink `delta` until it is
    /// below every margin (SPEC 9, step 6).
    pub max_refinements: usize,
    /// The second-order terms the search directions carry when they are
    /// second-order (SPEC 9, step 3); see [`Curvature`].
    pub second_order: Curvature,
    /// In each stage directions start first-order (Gauss-Newton, about a
    /// tenth of the cost) and switch to `second_order` for the rest of the
    /// stage after this many consecutive short steps (the line search cut
    /// the step below 1/2: the first-order model misses curvature that
    /// matters). 0: `second_order` from the first iteration.
    pub second_order_switch: usize,
    /// With `second_order_switch = 0`: number of first (whole-solve)
    /// iterations taken first-order anyway.
    pub first_order_iterations: usize,
    /// Start from the trajectory already in the workspace (projected onto the
    /// dynamics from the new initial state, with the regulator gains stored
    /// with it if it has any, see [`Workspace::shift`]) instead of SPEC 8's
    /// initial one, and, if that projection is feasible, at the last barrier
    /// stage instead of `eps_initial` (replanning: the stored trajectory
    /// solves a nearby problem). A projection that violates constraints only
    /// near its start (a disturbance of the initial state) is first repaired
    /// by a feasibility phase on a short window from the start (phase 1 in
    /// the log, counted in [`Outcome::feasibility_iterations`]); one that is
    /// still infeasible, or violates constraints further on, runs the whole
    /// continuation. If the new initial state violates a state constraint,
    /// the feasibility phase runs first as in a cold start.
    pub warm_start: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            max_iterations: 3000,
            max_time: f64::INFINITY,
            tolerance: 1e-10,
            stage_tolerance: 3e-2,
            feasibility_tolerance: 1e-6,
            armijo_c: 0.4,
            armijo_beta: 0.7,
            max_backtracks: 25,
            eps_initial: 1.0,
            eps_final: 1e-4,
            eps_factor: 0.1,
            delta_initial: 0.5,
            delta_factor: 0.03,
            kappa: 1.0,
            violation_weight: 20.0,
            feasibility_tracking_scale: 1e-3,
            feasibility_eps_final: 1e-4,
            max_refinements: 8,
            second_order: Curvature::Cost,
            second_order_switch: 2,
            first_order_iterations: 3,
            warm_start: false,
        }
    }
}

/// Where a numerical failure happened.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Evaluating the initial trajectory.
    Initial,
    /// Linearising the dynamics or computing the regulator.
    Linearisation,
    /// Computing the search direction.
    Direction,
    /// The line search.
    LineSearch,
}

/// Solver status: what an onboard caller acts on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Status {
    /// The last barrier stage met its tolerance.
    Converged,
    /// The iteration budget ran out; the best trajectory so far is returned.
    IterationLimit,
    /// The wall-clock budget ran out; the best trajectory so far is returned.
    TimeLimit,
    /// The line search found no decrease before the tolerance was met (the
    /// trajectory is the last accepted one).
    Stalled,
    /// The workspace is too small or a setting is out of range (named; see
    /// [`Settings::validate`]): nothing was computed.
    InvalidSetup(&'static str),
    /// A non-finite number or a failed factorisation at `knot` in `phase`.
    NumericalFailure {
        /// Where.
        phase: Phase,
        /// Knot index.
        knot: usize,
    },
}

impl Status {
    /// Short lowercase name (`converged`, `iteration_limit`, ...).
    pub fn name(&self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::IterationLimit => "iteration_limit",
            Status::TimeLimit => "time_limit",
            Status::Stalled => "stalled",
            Status::InvalidSetup(_) => "invalid_setup",
            Status::NumericalFailure { .. } => "numerical_failure",
        }
    }
}

/// One Newton iteration, as logged.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IterationRecord {
    /// Iteration index over the whole solve (0-based).
    pub iteration: usize,
    /// 1: feasibility phase; 2: optimisation.
    pub phase: u8,
    /// Barrier stage (0-based).
    pub stage: usize,
    /// Barrier weight of the stage.
    pub eps: f64,
    /// Relaxation of the stage.
    pub delta: f64,
    /// Objective of SPEC 6 (barrier excluded) after the step.
    pub cost: f64,
    /// Barrier terms after the step.
    pub barrier: f64,
    /// Newton decrement `-Dh zeta` at the start of the iteration.
    pub decrement: f64,
    /// Accepted step length `gamma`.
    pub step: f64,
    /// Whether the direction was first-order (Gauss-Newton).
    pub first_order: bool,
    /// Worst scaled constraint value `max c_j` after the step (> 0: violated).
    pub worst_violation: f64,
    /// Seconds since the solve started (0 without a clock).
    pub elapsed: f64,
    /// Knots the iteration worked on: the horizon's `N + 1`, or fewer in a
    /// feasibility phase on a window from the start.
    pub knots: usize,
}

/// Work on one knot: `work(k, knot)` for knot index `k`.
pub type KnotWork<'a> = dyn Fn(usize, &mut Knot) + Sync + 'a;

/// One step of a backward sweep through the knots: `sweep(k, knot)` for knot
/// index `k`; `false` ends the sweep.
pub type KnotSweep<'a> = dyn FnMut(usize, &mut Knot) -> bool + 'a;

/// What the solver needs from its caller: a clock, a progress sink and,
/// optionally, worker threads.
pub trait Environment {
    /// Seconds since an arbitrary epoch, or `None` without a clock (then the
    /// wall-clock budget is not enforced).
    fn now(&mut self) -> Option<f64> {
        None
    }
    /// Called after each accepted iteration.
    fn iteration(&mut self, _record: &IterationRecord) {}
    /// Runs `work(k, &mut knots[k])` for every knot, in any order and on any
    /// threads: each call reads and writes its own knot only, so the result
    /// does not depend on how the calls are spread (the solver sums over
    /// knots itself, in order). Then, or already while later work runs,
    /// runs `sweep(k, &mut knots[k])` on the calling thread for `k` from
    /// the last knot down to the first, each after `work(k)` and
    /// `sweep(k + 1)`, until a sweep returns `false` (the remaining work may
    /// then be left undone). The default runs the work in order on the
    /// calling thread, then the sweep; see `rdv_core::parallel` (feature
    /// `parallel`) for a thread pool that runs the sweep behind the work.
    fn for_each_knot(
        &mut self,
        knots: &mut [Knot],
        work: &KnotWork<'_>,
        sweep: &mut KnotSweep<'_>,
    ) {
        for (k, kn) in knots.iter_mut().enumerate() {
            work(k, kn);
        }
        for (k, kn) in knots.iter_mut().enumerate().rev() {
            if !sweep(k, kn) {
                break;
            }
        }
    }
}

/// An environment with no clock and no progress output.
#[derive(Clone, Copy, Debug, Default)]
pub struct Silent;
impl Environment for Silent {}

/// Per-knot solver memory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Knot {
    /// State of the current trajectory.
    pub x: State,
    /// Input of the current trajectory (unused at the last knot).
    pub u: Input,
    xd: State,
    ud: Input,
    a: JacX,
    b: JacU,
    k_reg: Gain,
    k_lq: Gain,
    k_ff: Input,
    grad_x: State,
    grad_u: Input,
    /// Blocks of the knot cost's Hessian `W` (SPEC 9, step 3).
    w_xx: JacX,
    w_ux: Gain,
    w_uu: SMatrix<f64, NU, NU>,
    /// Tracking cost of the current and of the trial trajectory (as the
    /// last evaluation found them).
    cost: f64,
    cost_trial: f64,
    z: State,
    v: Input,
    xt: State,
    ut: Input,
    rel: Relaxation,
    duals: [f64; NC],
    /// Margins of the current and of the trial trajectory (as the last
    /// evaluation found them; infinite where a constraint does not apply).
    margins: [f64; NC],
    margins_trial: [f64; NC],
}

impl Default for Knot {
    fn default() -> Self {
        Self {
            x: State::zeros(),
            u: Input::zeros(),
            xd: State::zeros(),
            ud: Input::zeros(),
            a: JacX::zeros(),
            b: JacU::zeros(),
            k_reg: Gain::zeros(),
            k_lq: Gain::zeros(),
            k_ff: Input::zeros(),
            grad_x: State::zeros(),
            grad_u: Input::zeros(),
            w_xx: JacX::zeros(),
            w_ux: Gain::zeros(),
            w_uu: SMatrix::zeros(),
            cost: 0.0,
            cost_trial: 0.0,
            z: State::zeros(),
            v: Input::zeros(),
            xt: State::zeros(),
            ut: Input::zeros(),
            rel: Relaxation::default(),
            duals: [0.0; NC],
            margins: [f64::INFINITY; NC],
            margins_trial: [f64::INFINITY; NC],
        }
    }
}

/// All memory the solver uses, provided by the caller: one [`Knot`] per
/// knot (`N + 1`) and room for the iteration log.
#[derive(Debug)]
pub struct Workspace<'a> {
    knots: &'a mut [Knot],
    log: &'a mut [IterationRecord],
    log_len: usize,
    used: usize,
}

impl<'a> Workspace<'a> {
    /// A workspace over caller memory: `knots` needs at least
    /// `problem.knots()` entries; the log keeps the first `log.len()` iterations.
    pub fn new(knots: &'a mut [Knot], log: &'a mut [IterationRecord]) -> Self {
        Self {
            knots,
            log,
            log_len: 0,
            used: 0,
        }
    }

    /// Bytes of solver memory per knot.
    pub const fn bytes_per_knot() -> usize {
        core::mem::size_of::<Knot>()
    }

    /// The knots of the last solve (`N + 1` of them).
    pub fn knots(&self) -> &[Knot] {
        self.knots.get(..self.used).unwrap_or(&[])
    }

    /// Mutable knots (all of the caller's memory), e.g. to seed a warm start.
    pub fn knots_mut(&mut self) -> &mut [Knot] {
        self.knots
    }

    /// The logged iterations of the last solve.
    pub fn log(&self) -> &[IterationRecord] {
        self.log.get(..self.log_len).unwrap_or(&[])
    }

    /// Shifts the stored plan `shift` knots earlier in time (for
    /// receding-horizon replanning), holding the last knot: each knot moves
    /// whole, its trajectory, regulator gains, and the linearisation and
    /// cost derivatives of the plan's last search direction (a warm start's
    /// repair models the merit beyond its window with them).
    pub fn shift(&mut self, shift: usize) {
        let n = self.knots.len();
        if shift == 0 || n == 0 {
            return;
        }
        for k in 0..n {
            let src = (k + shift).min(n - 1);
            if let Some(&kn) = self.knots.get(src) {
                if let Some(dst) = self.knots.get_mut(k) {
                    *dst = kn;
                }
            }
        }
    }

    /// Adapts the stored inputs, planned under `planned`'s wind, to `wind`
    /// (replanning after the wind estimate changed): each knot's inputs are
    /// [`Model::retrim`]med at its state, so the stored trajectory needs the
    /// same lift and thrust less drag as planned. Without it the warm
    /// start's projection under the new wind follows the plan with the old
    /// inputs, and the changed lift and drag carry it over constraints (a 1
    /// m/s change on straight: the load factor at the start, the ground near
    /// the end), which costs the whole barrier continuation.
    pub fn retrim(&mut self, planned: &Model, wind: &Wind) {
        for kn in self.knots.iter_mut() {
            kn.u = Input::from(planned.retrim(wind, &kn.x.into(), &kn.u.into()));
        }
    }
}

/// Where a solve spent its time \[s\] (measured with the caller's clock; zero without one).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timing {
    /// The search directions: the dynamics' Jacobians, the cost (and RK4)
    /// second derivatives, the regulator's and the direction's Riccati
    /// sweeps (run behind the per-knot work, so not timed apart) and the
    /// forward passes.
    pub direction: f64,
    /// The line search (projections and cost evaluations).
    pub line_search: f64,
}

/// The result of a solve (the trajectory is in the workspace).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// Status.
    pub status: Status,
    /// Newton iterations taken (both phases).
    pub iterations: usize,
    /// Of which in the feasibility phase.
    pub feasibility_iterations: usize,
    /// Barrier stages entered.
    pub stages: usize,
    /// SPEC 6 objective of the returned trajectory (barrier excluded).
    pub cost: f64,
    /// Barrier terms of the returned trajectory, in its last stage.
    pub barrier: f64,
    /// Last Newton decrement computed.
    pub decrement: f64,
    /// Final barrier weight.
    pub eps: f64,
    /// Final relaxation.
    pub delta: f64,
    /// Seconds the solve took (0 without a clock).
    pub elapsed: f64,
    /// Where the time went.
    pub timing: Timing,
}

/// The solver's mutable state over one solve.
struct Pronto<'p, 'w, 'e> {
    p: &'p Problem,
    s: &'p Settings,
    knots: &'w mut [Knot],
    log: &'w mut [IterationRecord],
    log_len: usize,
    env: &'e mut dyn Environment,
    t0: Option<f64>,
    n: usize,
    iteration: usize,
    stage: usize,
    decrement: f64,
    phase: u8,
    timing: Timing,
    /// The number of steps the current trajectory's linearisation and
    /// regulator are valid for (`None`: stale). A stage change keeps the
    /// trajectory, and with it the linearisation.
    linearised: Option<usize>,
    /// The stage and grid the regulator `K` was last computed for: within
    /// a stage the projection keeps its `K`.
    regulator: Option<(usize, usize)>,
    /// The terminal cost of a repair window (see [`Pronto::repair`]), set
    /// only while the repair's window phase runs; the problem's own
    /// otherwise.
    window_end: Option<CostToGo>,
}

enum Direction {
    Found {
        dh: f64,
    },
    NotPositiveDefinite,
    Failed(usize),
    /// The dynamics' Jacobians or the regulator failed at this knot.
    Linearisation(usize),
}

/// A knot's cost model for the search direction (SPEC 9, step 3): Hessian
/// blocks `W` and gradient.
struct Quadratic {
    xx: JacX,
    ux: Gain,
    uu: SMatrix<f64, NU, NU>,
    x: State,
    u: Input,
}

/// The projection regulator's backward Riccati recursion (SPEC 9, step 1):
/// its weights `Q_r dt`, `R_r dt` and the cost-to-go `pm` of the knot after
/// the one it steps through next (the terminal `P_r` at first).
struct Regulator {
    q: JacX,
    r: SMatrix<f64, NU, NU>,
    pm: JacX,
}

impl Regulator {
    fn new(p: &Problem) -> Self {
        let w = &p.weights;
        Self {
            q: JacX::from_diagonal(&SVector::from(w.q_reg.map(|v| v * p.dt))),
            r: SMatrix::from_diagonal(&SVector::from(w.r_reg.map(|v| v * p.dt))),
            pm: JacX::from_diagonal(&SVector::from(w.p_reg)),
        }
    }

    /// One backward step through knot `kn`'s dynamics: its gain into
    /// `kn.k_reg`, and its cost-to-go for the next step; `false` (the gain
    /// left as it was) if the step fails.
    #[inline(always)]
    fn step(&mut self, kn: &mut Knot) -> bool {
        let (a, b) = (&kn.a, &kn.b);
        let bt_p = b.transpose() * self.pm;
        let Some(chol) = (self.r + bt_p * b).cholesky() else {
            return false;
        };
        let gain = chol.inverse() * (bt_p * a);
        let acl = a - b * gain;
        let next = self.q + a.transpose() * self.pm * acl;
        self.pm = 0.5 * (next + next.transpose());
        if !finite(&self.pm) {
            return false;
        }
        kn.k_reg = gain;
        true
    }
}

/// One step of the backward Riccati sweep of the search direction (SPEC 9,
/// step 3) through a knot with dynamics `(a, b)` and cost model `w`: the
/// cost-to-go `(pm, pv)` (Hessian, gradient) of the next knot becomes this
/// knot's; returns the feedback and feedforward gains, or `None` where
/// `R_uu + B^T P B` is not positive definite.
#[inline(always)]
fn riccati_step(
    a: &JacX,
    b: &JacU,
    w: &Quadratic,
    pm: &mut JacX,
    pv: &mut State,
) -> Option<(Gain, Input)> {
    let bt_p = b.transpose() * *pm;
    let quu = w.uu + bt_p * b;
    let qux = w.ux + bt_p * a;
    let qxx = w.xx + a.transpose() * *pm * a;
    let qx = w.x + a.transpose() * *pv;
    let qu = w.u + b.transpose() * *pv;
    let inv = quu.cholesky()?.inverse();
    let k_lq = inv * qux;
    let k_ff = inv * qu;
    let p_next = qxx - qux.transpose() * k_lq;
    *pm = 0.5 * (p_next + p_next.transpose());
    *pv = qx - qux.transpose() * k_ff;
    Some((k_lq, k_ff))
}

/// The merit beyond a window's end as the stored plan's last search
/// direction modelled it (its Riccati sweep's cost-to-go, expanded about the
/// plan's state there): `V(x) = g^T (x - at) + 1/2 (x - at)^T H (x - at)`.
#[derive(Clone, Copy, Debug)]
struct CostToGo {
    at: State,
    gradient: State,
    hessian: JacX,
}

impl CostToGo {
    fn value(&self, x: &State) -> f64 {
        let d = x - self.at;
        self.gradient.dot(&d) + 0.5 * d.dot(&(self.hessian * d))
    }

    /// Gradient and Hessian over the stacked `(x, u)`, times `scale`.
    fn derivatives(&self, x: &State, scale: f64) -> ([f64; NXU], HessXU) {
        let grad = (self.gradient + self.hessian * (x - self.at)) * scale;
        let mut g = [0.0; NXU];
        for (gi, v) in g.iter_mut().zip(grad.iter()) {
            *gi = *v;
        }
        let mut h = HessXU::zeros();
        h.fixed_view_mut::<NX, NX>(0, 0)
            .copy_from(&(self.hessian * scale));
        (g, h)
    }
}

/// The Jacobians `A = dF/dx`, `B = dF/du` of knot `kn`'s step into the knot,
/// setting `bad` if they are not finite: checked where computed, as a scan
/// on the calling thread afterwards reads the worker's Jacobians from its
/// cache (measured, straight k_aggr 0.5: 1.3 ms a solve on one thread, 2.4
/// to 3.2 ms on two).
fn linearise_at(p: &Problem, kn: &mut Knot, bad: &AtomicBool) {
    let (_, a, b) = step_jacobian(&p.model, &kn.x, &kn.u, p.dt);
    kn.a = a;
    kn.b = b;
    if !(finite(&a) && finite(&b)) {
        bad.store(true, Ordering::Relaxed);
    }
}

/// The kind of knot `k` on a grid of `n` steps.
fn knot_kind(k: usize, n: usize) -> KnotKind {
    if k == 0 {
        KnotKind::First
    } else if k >= n {
        KnotKind::Terminal
    } else {
        KnotKind::Interior
    }
}

/// Whether every entry of a matrix or vector is finite (over its storage
/// slice: nalgebra's element iterator is several times slower).
fn finite<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> bool {
    m.as_slice().iter().all(|e| e.is_finite())
}

/// How a knot stores a margin that does not apply to it (it changes
/// neither the worst violation nor the smallest margin).
const NOT_APPLICABLE: f64 = f64::INFINITY;

/// The sums over the knots that make a [`Value`].
struct Totals {
    cost: f64,
    barrier: f64,
    worst: f64,
    least: f64,
}

impl Default for Totals {
    fn default() -> Self {
        Self {
            cost: 0.0,
            barrier: 0.0,
            worst: f64::NEG_INFINITY,
            least: f64::INFINITY,
        }
    }
}

impl Totals {
    /// Adds a knot's tracking cost, barrier and stored margins (elastic
    /// where `mask` has the constraint's bit).
    fn add(&mut self, cost: f64, barrier: f64, margins: &[f64; NC], mask: u32) {
        self.cost += cost;
        self.barrier += barrier;
        for (j, z) in margins.iter().enumerate() {
            self.worst = self.worst.max(-z);
            if mask & (1 << j) == 0 {
                self.least = self.least.min(*z);
            }
        }
    }

    /// The totals as the value of a stage with parameters `sp`.
    fn value(&self, sp: &StageParams) -> Value {
        Value {
            cost: self.cost,
            barrier: self.barrier,
            merit: sp.tracking_scale * self.cost + self.barrier,
            worst_violation: self.worst,
            smallest_margin: self.least,
        }
    }
}

/// Objective and merit of a continuation stage.
#[derive(Clone, Copy)]
struct Value {
    /// SPEC 6 objective (unscaled tracking).
    cost: f64,
    /// Barrier terms.
    barrier: f64,
    /// What the stage minimises: scaled tracking plus barrier.
    merit: f64,
    /// Worst scaled constraint value (largest `-z`) over the applicable knots.
    worst_violation: f64,
    /// Smallest margin over the constraints not in elastic mode.
    smallest_margin: f64,
}

impl<'p, 'w, 'e> Pronto<'p, 'w, 'e> {
    /// A solver over the workspace's memory, at its first iteration.
    fn new(
        p: &'p Problem,
        s: &'p Settings,
        workspace: &'w mut Workspace<'_>,
        env: &'e mut dyn Environment,
        t0: Option<f64>,
    ) -> Self {
        Self {
            p,
            s,
            knots: &mut *workspace.knots,
            log: &mut *workspace.log,
            log_len: 0,
            env,
            t0,
            n: p.steps,
            iteration: 0,
            stage: 0,
            decrement: f64::NAN,
            phase: 0,
            timing: Timing::default(),
            linearised: None,
            regulator: None,
            window_end: None,
        }
    }

    /// The desired curve (SPEC 7) into the knots, and no relaxation.
    fn set_desired(&mut self) {
        let (p, n) = (self.p, self.n);
        for (k, kn) in self.knots.iter_mut().enumerate().take(n + 1) {
            let (xd, ud) = p.desired(p.time(k));
            kn.xd = xd;
            kn.ud = ud;
            kn.rel = Relaxation::default();
        }
    }

    /// A warm start's first trajectory: the stored curve projected onto the
    /// dynamics from the new initial state into the trial arrays, with the
    /// stored regulator where the knots hold one (a shifted plan's: any
    /// finite `K` defines a valid projection, and the plan's saves a
    /// linearisation and a regulator sweep), else one along the curve.
    /// `false` if that fails.
    fn project_stored(&mut self) -> bool {
        let n = self.n;
        let stored = self.knots.iter().take(n).all(|kn| finite(&kn.k_reg))
            && self.knots.iter().take(n).any(|kn| kn.k_reg.amax() > 0.0);
        let ok = if stored {
            self.regulator = Some((0, n));
            true
        } else {
            self.linearise().is_ok()
        };
        // z keeps the plan's states until the first search direction: a
        // repair expands the cost beyond its window about them
        for kn in self.knots.iter_mut().take(n + 1) {
            kn.z = kn.x;
            kn.v = Input::zeros();
        }
        ok && self.project_curve(|_, kn| (kn.x, kn.u))
    }

    fn elapsed(&mut self) -> f64 {
        match (self.t0, self.env.now()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// Objective, barrier and merit of the trial (`xt`, `ut`) or current
    /// trajectory, whose margins it keeps in the knots (for the multipliers).
    fn evaluate(&mut self, sp: &StageParams, trial: bool) -> Value {
        let (p, n, kappa) = (self.p, self.n, self.s.kappa);
        let window_end = self.window_end;
        // on the calling thread, summed as it goes: a knot's evaluation is
        // a fraction of a microsecond, less than a worker's wake-up and the
        // move of the trial trajectory and the margins between the cores'
        // caches (measured, straight k_aggr 0.5, two threads: the parallel
        // pass 7.2 to 7.7 ms a solve and the sums 2.4 to 3.1 ms, against 4.9
        // to 5.3 and 1.3 ms on one)
        let mut totals = Totals::default();
        for (k, kn) in self.knots.iter_mut().enumerate().take(n + 1) {
            let (x, u) = if trial { (kn.xt, kn.ut) } else { (kn.x, kn.u) };
            let kind = knot_kind(k, n);
            let xa: [f64; NX] = x.into();
            let ua: [f64; NU] = u.into();
            let cost = match window_end.filter(|_| kind == KnotKind::Terminal) {
                Some(v) => v.value(&x),
                None => p.tracking(kind, &xa, &ua, &kn.xd, &kn.ud),
            };
            let m = p.margins(kind, &xa, &ua, kappa, &kn.rel.shift);
            let barrier = p.barrier_of(&m, sp, &kn.rel);
            let (cost_slot, store) = if trial {
                (&mut kn.cost_trial, &mut kn.margins_trial)
            } else {
                (&mut kn.cost, &mut kn.margins)
            };
            *cost_slot = cost;
            for (z, slot) in m.iter().zip(store.iter_mut()) {
                *slot = z.unwrap_or(NOT_APPLICABLE);
            }
            totals.add(cost, barrier, store, kn.rel.mask);
        }
        totals.value(sp)
    }

    /// [`Self::evaluate`] of the current trajectory from the margins and
    /// costs its last evaluation kept, for stage parameters or elastic
    /// marks that changed since (the margins depend on neither, only on the
    /// trajectory and the bounds' shifts): the same
    /// value to the bit, without the constraints and the tracking cost.
    fn revalue(&self, sp: &StageParams) -> Value {
        let (p, n) = (self.p, self.n);
        let mut totals = Totals::default();
        for kn in self.knots.iter().take(n + 1) {
            let m = kn.margins.map(|z| (z != NOT_APPLICABLE).then_some(z));
            let barrier = p.barrier_of(&m, sp, &kn.rel);
            totals.add(kn.cost, barrier, &kn.margins, kn.rel.mask);
        }
        totals.value(sp)
    }

    /// Linearises the dynamics along the current trajectory and computes the
    /// regulator `K` of the projection operator along it (SPEC 9, step 1),
    /// apart from a search direction (which does both itself, see
    /// [`Self::direction`]): a warm start without stored gains projects
    /// with these. `Err(k)`: they failed at knot `k`.
    fn linearise(&mut self) -> Result<(), usize> {
        let (p, n) = (self.p, self.n);
        let bad_jacobian = AtomicBool::new(false);
        let mut reg = Regulator::new(p);
        let mut failed = None;
        let mut swept = n + 1;
        let knots = self.knots.get_mut(..=n).unwrap_or(&mut []);
        self.env.for_each_knot(
            knots,
            &|k, kn| {
                if k < n {
                    linearise_at(p, kn, &bad_jacobian);
                }
            },
            &mut |k, kn| {
                swept = k;
                if k >= n {
                    return true;
                }
                if bad_jacobian.load(Ordering::Relaxed) || !reg.step(kn) {
                    failed = Some(k);
                    return false;
                }
                true
            },
        );
        if bad_jacobian.load(Ordering::Relaxed) {
            return Err(self.first_bad_jacobian());
        }
        if let Some(k) = failed.or((swept != 0).then_some(swept)) {
            return Err(k);
        }
        self.linearised = Some(n);
        self.regulator = Some((self.stage, n));
        Ok(())
    }

    /// The first knot whose Jacobians are not finite (a pass that found
    /// one may have stopped before computing every knot's).
    fn first_bad_jacobian(&self) -> usize {
        let (p, n) = (self.p, self.n);
        let bad = self.knots.iter().take(n).position(|kn| {
            let (_, a, b) = step_jacobian(&p.model, &kn.x, &kn.u, p.dt);
            !(finite(&a) && finite(&b))
        });
        bad.unwrap_or(0)
    }

    /// Search direction by the backward Riccati sweep and forward pass
    /// (SPEC 9, steps 2-3) with the second derivatives `curvature` names.
    /// Linearises the dynamics along the current trajectory first unless
    /// that is done, and at the first linearisation of a stage computes the
    /// projection's regulator `K` along it (SPEC 9, step 1): any stabilising
    /// `K` defines a valid projection with the same fixed points, and
    /// recomputing it once per stage halves the linearisation (measured:
    /// same iterations on straight, 584 against 597 on turn90). The knots'
    /// Jacobians and cost derivatives are computed in one pass and the
    /// sweeps run behind it ([`Environment::for_each_knot`]).
    fn direction(&mut self, sp: &StageParams, curvature: Curvature, pd: bool) -> Direction {
        let first_order = curvature == Curvature::None;
        let (p, n) = (self.p, self.n);
        let sp = *sp;
        let window_end = self.window_end;
        let jacobians = self.linearised != Some(n);
        let regulate = jacobians && self.regulator != Some((self.stage, n));
        let bad_jacobian = AtomicBool::new(false);
        // each knot's Jacobians and cost derivatives, independent of one another
        let work = |k: usize, kn: &mut Knot| {
            let kind = knot_kind(k, n);
            if jacobians && kind != KnotKind::Terminal {
                linearise_at(p, kn, &bad_jacobian);
            }
            let u = if kind == KnotKind::Terminal {
                Input::zeros()
            } else {
                kn.u
            };
            let duals = pd.then_some(&kn.duals);
            let (g, h) = match window_end.filter(|_| kind == KnotKind::Terminal) {
                Some(v) => {
                    let (g, h) = v.derivatives(&kn.x, sp.tracking_scale);
                    p.with_barrier_derivatives(
                        kind,
                        &kn.x,
                        &u,
                        &sp,
                        &kn.rel,
                        duals,
                        first_order,
                        g,
                        h,
                    )
                }
                None => p.cost_derivatives(
                    kind,
                    &kn.x,
                    &u,
                    &kn.xd,
                    &kn.ud,
                    &sp,
                    &kn.rel,
                    duals,
                    first_order,
                ),
            };
            kn.grad_x = State::from_fn(|i, _| g.get(i).copied().unwrap_or(0.0));
            kn.grad_u = Input::from_fn(|i, _| g.get(NX + i).copied().unwrap_or(0.0));
            kn.w_xx = h.fixed_view::<NX, NX>(0, 0).into_owned();
            kn.w_ux = h.fixed_view::<NU, NX>(NX, 0).into_owned();
            kn.w_uu = h.fixed_view::<NU, NU>(NX, NX).into_owned();
        };
        let mut reg = Regulator::new(p);
        let mut pm = JacX::zeros();
        let mut pv = State::zeros();
        let mut lambda = State::zeros();
        let mut failure = None;
        // the last knot swept: a caller's environment that ends the sweep
        // early is a failure, not a direction
        let mut swept = n + 1;
        let mut sweep = |k: usize, kn: &mut Knot| -> bool {
            swept = k;
            if k >= n {
                pm = kn.w_xx;
                pv = kn.grad_x;
                lambda = kn.grad_x;
                return true;
            }
            if bad_jacobian.load(Ordering::Relaxed) {
                return false;
            }
            if regulate && !reg.step(kn) {
                failure = Some(Direction::Linearisation(k));
                return false;
            }
            let (a, b) = (kn.a, kn.b);
            if failure.is_some() {
                // the linearisation and regulator are still completed, for
                // the first-order direction that follows a failed one
                return true;
            }
            let (gx, gu) = (kn.grad_x, kn.grad_u);
            // W_k: Hessian of l plus the projection's second-order term (SPEC 9, step 3)
            let (mut wxx, mut wux, mut wuu) = (kn.w_xx, kn.w_ux, kn.w_uu);
            if curvature == Curvature::Full {
                let (_, _, _, hf) = step_hessian(&p.model, &kn.x, &kn.u, p.dt, &lambda);
                wxx += hf.fixed_view::<NX, NX>(0, 0);
                wux += hf.fixed_view::<NU, NX>(NX, 0);
                wuu += hf.fixed_view::<NU, NU>(NX, NX);
            }
            let w = Quadratic {
                xx: wxx,
                ux: wux,
                uu: wuu,
                x: gx,
                u: gu,
            };
            let Some((k_lq, k_ff)) = riccati_step(&a, &b, &w, &mut pm, &mut pv) else {
                failure = Some(Direction::NotPositiveDefinite);
                return jacobians;
            };
            // closed-loop costate of the projection (SPEC 9, step 2), which
            // only the RK4 Hessian term weights: (A - B K)^T lambda + gx -
            // K^T gu without forming A - B K
            if curvature == Curvature::Full {
                lambda = a.transpose() * lambda + gx
                    - kn.k_reg.transpose() * (b.transpose() * lambda + gu);
            }
            if !(finite(&lambda) && finite(&pv) && finite(&pm)) {
                failure = Some(Direction::Failed(k));
                return jacobians;
            }
            kn.k_lq = k_lq;
            kn.k_ff = k_ff;
            true
        };
        let knots = self.knots.get_mut(..=n).unwrap_or(&mut []);
        self.env.for_each_knot(knots, &work, &mut sweep);
        if bad_jacobian.load(Ordering::Relaxed) {
            return Direction::Linearisation(self.first_bad_jacobian());
        }
        if let Some(Direction::Linearisation(k)) = failure {
            return Direction::Linearisation(k);
        }
        if swept == 0 {
            if jacobians {
                self.linearised = Some(n);
            }
            if regulate {
                self.regulator = Some((self.stage, n));
            }
        }
        match failure {
            Some(f) => return f,
            None if swept != 0 => return Direction::Failed(swept),
            None => {}
        }
        let mut z = State::zeros();
        let mut dh = 0.0;
        for kn in self.knots.iter_mut().take(n) {
            let v = -(kn.k_lq * z) - kn.k_ff;
            kn.z = z;
            kn.v = v;
            dh += kn.grad_x.dot(&z) + kn.grad_u.dot(&v);
            z = kn.a * z + kn.b * v;
        }
        if let Some(kn) = self.knots.get_mut(n) {
            kn.z = z;
            kn.v = Input::zeros();
            dh += kn.grad_x.dot(&z);
        }
        if dh.is_finite() {
            Direction::Found { dh }
        } else {
            Direction::Failed(0)
        }
    }

    /// The projection `P(x + gamma z, u + gamma v)` into the trial arrays
    /// (SPEC 9, step 1); `false` if it leaves the finite numbers.
    fn project(&mut self, gamma: f64) -> bool {
        self.project_curve(|_, kn| (kn.x + kn.z * gamma, kn.u + kn.v * gamma))
    }

    /// The projection `P(alpha, mu)` (SPEC 9, step 1) of the curve
    /// `curve(k, knot) = (alpha_k, mu_k)` into the trial arrays, with the
    /// regulator gains the knots hold; `false` if it leaves the finite
    /// numbers.
    fn project_curve(&mut self, curve: impl Fn(usize, &Knot) -> (State, Input)) -> bool {
        let (p, n) = (self.p, self.n);
        let mut x = p.x0;
        for (k, kn) in self.knots.iter_mut().enumerate().take(n + 1) {
            kn.xt = x;
            if k == n {
                kn.ut = kn.u;
                break;
            }
            let (alpha, mu) = curve(k, kn);
            let u = mu - kn.k_reg * (x - alpha);
            kn.ut = u;
            x = step(&p.model, &x, &u, p.dt);
            if !finite(&x) {
                return false;
            }
        }
        true
    }

    /// Multiplier estimates at their primal values `-eps beta'(z)` (`eps / z`
    /// in the log branch) on the current trajectory.
    ///
    /// The search direction takes the barrier's curvature in the log branch
    /// as `lambda / z` with these multipliers instead of the primal
    /// `eps / z^2` (the primal-dual Hessian of interior-point methods; the
    /// gradient, the merit and so the fixed points are the primal
    /// barrier's). After `eps` shrinks, the primal curvature is `eps' / eps`
    /// times too soft on the active constraints and Newton's step overshoots
    /// them by about that factor, to be cut back by the line search for many
    /// iterations; the multipliers remember the curvature. They are used
    /// in a stage that cut a step, or whose predecessor did. Measured
    /// (straight, k_aggr 0, 0.25, 0.5, 0.75, 1, stage tolerance 3e-2): 11,
    /// 10, 9, 22, 36 iterations primal throughout, 11, 12, 12, 14, 16
    /// primal-dual throughout, 11, 10, 9, 15, 18 with this rule; turn90
    /// k_aggr 0.5: 518 against 589 primal.
    ///
    /// Reads the margins the last [`Self::evaluate`] of the current
    /// trajectory kept.
    fn reset_duals(&mut self, sp: &StageParams) {
        let n = self.n;
        for (k, kn) in self.knots.iter_mut().enumerate().take(n + 1) {
            let kind = knot_kind(k, n);
            let items = kn
                .margins
                .iter()
                .zip(kn.duals.iter_mut())
                .zip(CONSTRAINTS.iter());
            for (j, ((z, l), info)) in items.enumerate() {
                *l = if kind.applies(info.involves_input) {
                    -sp.slopes(j, kn.rel.mask, *z).0
                } else {
                    0.0
                };
            }
        }
    }

    /// Primal-dual update of the multipliers for the step `gamma` from the
    /// current to the trial trajectory (before [`Self::accept`]): Newton on
    /// `lambda z = eps` along the margins' actual change, kept within a
    /// factor [`DUAL_BAND`] of `eps / z`; primal in the relaxed branch and
    /// for elastic constraints. Reads the margins the evaluations of the
    /// current and the trial trajectory kept.
    fn update_duals(&mut self, sp: &StageParams, gamma: f64) {
        let n = self.n;
        for (k, kn) in self.knots.iter_mut().enumerate().take(n + 1) {
            let kind = knot_kind(k, n);
            let items = kn
                .margins
                .iter()
                .zip(kn.margins_trial.iter())
                .zip(kn.duals.iter_mut())
                .zip(CONSTRAINTS.iter());
            for (j, (((z0, z1), l), info)) in items.enumerate() {
                if !kind.applies(info.involves_input) {
                    *l = 0.0;
                    continue;
                }
                let elastic = kn.rel.mask & (1 << j) != 0;
                if elastic || *z0 <= sp.delta || *z1 <= sp.delta {
                    *l = -sp.slopes(j, kn.rel.mask, *z1).0;
                } else {
                    let lam = *l + gamma * (sp.eps / z0 - *l) - *l * (z1 - z0) / z0;
                    *l = lam.clamp(sp.eps / (DUAL_BAND * z1), DUAL_BAND * sp.eps / z1);
                }
            }
        }
    }

    /// Makes the trial trajectory (last evaluated) the current one.
    fn accept(&mut self) {
        self.linearised = None;
        for kn in self.knots.iter_mut().take(self.n + 1) {
            kn.x = kn.xt;
            kn.u = kn.ut;
            kn.cost = kn.cost_trial;
            kn.margins = kn.margins_trial;
        }
    }

    /// Marks the violated constraints as elastic (feasibility phase); marks
    /// stay for the rest of the phase so the barrier does not flip. Reads
    /// the margins the last [`Self::evaluate`] of the current trajectory
    /// kept (a constraint that does not apply is kept as
    /// [`NOT_APPLICABLE`], never violated).
    fn mark_violations(&mut self) {
        for kn in self.knots.iter_mut().take(self.n + 1) {
            for (j, z) in kn.margins.iter().enumerate() {
                if *z < 0.0 {
                    kn.rel.mask |= 1 << j;
                }
            }
        }
    }

    /// Whether a state constraint is violated at knot `k`, the end of the
    /// window the last feasibility phase solved on: reads the margins its
    /// last evaluation kept, which took that knot as the terminal one (state
    /// constraints only).
    fn violated_at(&self, k: usize) -> bool {
        self.knots
            .get(k)
            .is_some_and(|kn| kn.margins.iter().any(|z| *z < 0.0))
    }

    /// Feasibility phase on the first `window` steps: one continuation with
    /// the violated constraints elastic (marked again after each stage) and
    /// the tracking cost weighted by `tracking_scale`, down to
    /// `feasibility_eps_final` and `feasibility_tolerance`. Leaves the
    /// horizon and the knots beyond the window as they were.
    fn window_phase(
        &mut self,
        window: usize,
        sp: &StageParams,
        tracking_scale: f64,
    ) -> Result<Value, Status> {
        let (s, n) = (self.s, self.n);
        self.phase = 1;
        self.n = window;
        for kn in self.knots.iter_mut().take(n + 1) {
            kn.rel = Relaxation::default();
        }
        let mut fp = StageParams {
            tracking_scale,
            ..*sp
        };
        // the margins without the bounds' shifts, then the marks they call for
        self.evaluate(&fp, false);
        self.mark_violations();
        let value = self.revalue(&fp);
        let r = self.continuation(
            &mut fp,
            value,
            s.feasibility_eps_final.max(s.eps_final),
            (s.feasibility_tolerance, s.feasibility_tolerance),
            true,
        );
        self.stage += 1;
        self.n = n;
        r
    }

    /// The window a warm start's violations lie in, if they are local to
    /// its start: one and a half times the steps to the last violated knot,
    /// at least [`REPAIR_WINDOW`], at most a quarter of the horizon (a
    /// violation further on, as a wind change leaves at the end, is not a
    /// transient of the new initial state). Reads the margins the last
    /// [`Self::evaluate`] of the current trajectory kept.
    ///
    /// Measured (straight k_aggr 0.5, one second into the plan, 2 m higher
    /// and 1 m/s slower times 0.25, 0.5, 0.75, 1, 1.5; knot iterations of the
    /// warm solve over a cold solve of the same problem): 0.18, 0.19, 0.24,
    /// 0.26, 0.44 with these; 0.18, 0.20, -, 0.27, 0.47 with twice the
    /// steps; 0.18, 0.19, 0.49, 0.36, 0.58 with 1.25 times; 0.24, 0.25, -,
    /// 0.26, 0.44 with a 2 s shortest window, 0.20, 0.22, -, 0.26, 0.44 with
    /// 5 s.
    fn repair_window(&self) -> Option<usize> {
        let n = self.n;
        let last = self
            .knots
            .iter()
            .take(n + 1)
            .rposition(|kn| kn.margins.iter().any(|z| *z <= 0.0))?;
        let shortest = (REPAIR_WINDOW / self.p.dt) as usize;
        let window = (3 * (last + 1) / 2).max(shortest).min(n);
        (window <= n / 4).then_some(window)
    }

    /// Repairs a warm start whose projection violates constraints near its
    /// start: the feasibility phase on `window` at full tracking (the
    /// problem itself there, the violated constraints elastic), then the
    /// rest of the stored curve projected again from the window's new end
    /// (with the stored gains). Returns the smallest margin of the result,
    /// or `-inf` if that projection left the finite numbers: SPEC 8's
    /// initial inputs are then rolled out from the window's end instead, so
    /// the knots stay a trajectory (a budget may end the solve there).
    ///
    /// The window ends in the plan's own model of the merit beyond it
    /// ([`Self::plan_cost_to_go`]) where the knots hold one, else in the
    /// problem's terminal cost. Measured (straight k_aggr 0.5, 2 m higher
    /// and 1 m/s slower one second in): the horizon's first decrement after
    /// the repair 7.1e-6 against 7.5e-3 with the terminal cost, 2 horizon
    /// iterations against 3, 24 window iterations against 27.
    fn repair(&mut self, window: usize, sp: &StageParams) -> Result<f64, Status> {
        let Some(old) = self.knots.get(window).map(|kn| kn.x) else {
            return Ok(f64::NEG_INFINITY);
        };
        self.window_end = self.plan_cost_to_go(window);
        let r = self.window_phase(window, sp, 1.0);
        self.window_end = None;
        for kn in self.knots.iter_mut() {
            kn.rel = Relaxation::default();
        }
        // also after a budget ended the phase: the result must be a
        // trajectory. The window's trajectory projects onto itself; beyond
        // it the stored curve is the reference (at the window's end, the
        // state it had there)
        let projected = self.project_curve(|k, kn| (if k == window { old } else { kn.x }, kn.u));
        if projected {
            self.accept();
        } else {
            let u0 = initial_inputs(&self.p.model, &self.p.uav0);
            self.roll_from(window, &u0);
        }
        r.map(|_| {
            if projected {
                self.evaluate(sp, false).smallest_margin
            } else {
                f64::NEG_INFINITY
            }
        })
    }

    /// The merit from knot `from` to the grid's end as the stored plan's
    /// last search direction modelled it: its Riccati sweep (SPEC 9, step 3)
    /// run again over the knots' stored linearisation and cost derivatives
    /// (moved with the knots by [`Workspace::shift`]), about the plan's states
    /// (kept in `z` by the warm start). `None` if the knots hold no such
    /// model (a cold workspace's zeros) or it is not finite.
    fn plan_cost_to_go(&self, from: usize) -> Option<CostToGo> {
        let n = self.n;
        let last = self.knots.get(n)?;
        let mut pm = last.w_xx;
        let mut pv = last.grad_x;
        for kn in self.knots.get(from..n)?.iter().rev() {
            let w = Quadratic {
                xx: kn.w_xx,
                ux: kn.w_ux,
                uu: kn.w_uu,
                x: kn.grad_x,
                u: kn.grad_u,
            };
            riccati_step(&kn.a, &kn.b, &w, &mut pm, &mut pv)?;
        }
        let at = self.knots.get(from)?.z;
        (finite(&pm) && finite(&pv) && finite(&at)).then_some(CostToGo {
            at,
            gradient: pv,
            hessian: pm,
        })
    }

    /// Rolls `u` out from the state at knot `from` to the end of the grid.
    fn roll_from(&mut self, from: usize, u: &Input) {
        let (p, n) = (self.p, self.n);
        let Some(start) = self.knots.get(from).map(|kn| kn.x) else {
            return;
        };
        self.linearised = None;
        let tail = self.knots.get_mut(from..=n).unwrap_or(&mut []);
        roll(&p.model, &start, u, p.dt, n - from, |k, x, uk| {
            if let Some(kn) = tail.get_mut(k) {
                kn.x = *x;
                kn.u = *uk;
            }
        });
    }

    /// Ends the feasibility phase: each state constraint still violated (the
    /// dynamics cannot avoid it from this initial state) gets its bound moved
    /// out to just beyond its violation; input constraints are never moved
    /// (they can always be met). Elastic mode ends.
    fn shift_bounds(&mut self, window: usize) {
        let p = self.p;
        for kn in self.knots.iter_mut().take(window + 1) {
            let xa: [f64; NX] = kn.x.into();
            let ua: [f64; NU] = kn.u.into();
            let c = scaled(&p.model, &p.limits, &xa, &ua);
            let items = c
                .iter()
                .zip(kn.rel.shift.iter_mut())
                .zip(CONSTRAINTS.iter());
            for (j, ((cj, shift), info)) in items.enumerate() {
                if kn.rel.mask & (1 << j) != 0 && *cj > 0.0 && !info.involves_input {
                    // a margin the next phase's barrier can start from
                    *shift = cj * (1.0 + SHIFT_MARGIN) + 1e-6;
                }
            }
        }
        for kn in self.knots.iter_mut() {
            kn.rel.mask = 0;
        }
    }

    /// One barrier continuation (SPEC 9, step 6): Newton iterations per
    /// stage, `eps` and `delta` shrinking from `sp` down to `eps_final`, then
    /// `delta` refined until it is below every margin, from the current
    /// trajectory, whose value under `sp` is `value`. With `mark`, the state
    /// constraints still violated after a stage turn elastic.
    fn continuation(
        &mut self,
        sp: &mut StageParams,
        mut value: Value,
        eps_final: f64,
        (stage_tolerance, last_tolerance): (f64, f64),
        mark: bool,
    ) -> Result<Value, Status> {
        let s = self.s;
        if !value.merit.is_finite() {
            return Err(Status::NumericalFailure {
                phase: Phase::Initial,
                knot: 0,
            });
        }
        let mut refinements = 0usize;
        self.reset_duals(sp);
        let mut short_prev = false;
        loop {
            let last_stage = sp.eps <= eps_final * (1.0 + 1e-12);
            let tol = if last_stage {
                last_tolerance
            } else {
                stage_tolerance
            };
            let mut short_steps = 0usize;
            // iterations left before the next second-order attempt
            let mut backoff = 0usize;
            // primal-dual curvature where steps were cut, in this stage or
            // the one before (see `reset_duals`); primal elsewhere, which
            // converges faster when no step is cut (measured)
            let mut pd_mode = short_prev;
            short_prev = false;
            loop {
                let t_start = self.elapsed();
                let second = backoff == 0
                    && if s.second_order_switch == 0 {
                        self.iteration >= s.first_order_iterations
                    } else {
                        short_steps >= s.second_order_switch
                    };
                backoff = backoff.saturating_sub(1);
                let mut curvature = if second {
                    s.second_order
                } else {
                    Curvature::None
                };
                let mut dir = self.direction(sp, curvature, pd_mode);
                let uphill = matches!(dir, Direction::Found { dh } if dh >= 0.0);
                if curvature != Curvature::None
                    && (uphill || matches!(dir, Direction::NotPositiveDefinite))
                {
                    // SPEC 9 step 3: not positive definite, drop the second-order terms
                    curvature = Curvature::None;
                    backoff = SECOND_ORDER_BACKOFF;
                    dir = self.direction(sp, curvature, pd_mode);
                }
                let first_order = curvature == Curvature::None;
                let dh = match dir {
                    Direction::Found { dh } => dh,
                    Direction::NotPositiveDefinite => {
                        return Err(Status::NumericalFailure {
                            phase: Phase::Direction,
                            knot: 0,
                        })
                    }
                    Direction::Failed(k) => {
                        return Err(Status::NumericalFailure {
                            phase: Phase::Direction,
                            knot: k,
                        })
                    }
                    Direction::Linearisation(k) => {
                        return Err(Status::NumericalFailure {
                            phase: Phase::Linearisation,
                            knot: k,
                        })
                    }
                };
                let t_direction = self.elapsed();
                self.timing.direction += t_direction - t_start;
                let decrement = -dh;
                self.decrement = decrement;
                let scale = value.merit.abs().max(1.0);
                // an intermediate stage ends early only on a feasible
                // trajectory: a violation left behind meets the next stage's
                // smaller delta, whose quadratic branch is (1/delta_factor)^2
                // stiffer, and the steps stall
                let within = decrement <= tol * scale;
                let converged = within
                    && (last_stage
                        || decrement <= s.feasibility_tolerance * scale
                        || value.smallest_margin >= 0.0);
                if converged {
                    break;
                }
                if self.iteration >= s.max_iterations {
                    return Err(Status::IterationLimit);
                }
                if self.elapsed() > s.max_time {
                    return Err(Status::TimeLimit);
                }
                // Armijo line search on h(P(xi + gamma zeta)) (SPEC 9, step 4)
                let mut gamma = 1.0;
                let mut accepted = None;
                for _ in 0..=s.max_backtracks {
                    if self.project(gamma) {
                        let trial = self.evaluate(sp, true);
                        if trial.merit.is_finite()
                            && trial.merit <= value.merit + s.armijo_c * gamma * dh
                        {
                            accepted = Some(trial);
                            break;
                        }
                    }
                    gamma *= s.armijo_beta;
                }
                self.timing.line_search += self.elapsed() - t_direction;
                let Some(trial) = accepted else {
                    // no decrease left at round-off level
                    if last_stage {
                        return Err(Status::Stalled);
                    }
                    break;
                };
                self.update_duals(sp, gamma);
                self.accept();
                if gamma < 0.5 {
                    short_steps += 1;
                    pd_mode = true;
                    short_prev = true;
                } else if short_steps < s.second_order_switch {
                    short_steps = 0;
                }
                value = trial;
                let rec = IterationRecord {
                    iteration: self.iteration,
                    phase: self.phase,
                    stage: self.stage,
                    eps: sp.eps,
                    delta: sp.delta,
                    cost: value.cost,
                    barrier: value.barrier,
                    decrement,
                    step: gamma,
                    first_order,
                    worst_violation: value.worst_violation,
                    elapsed: self.elapsed(),
                    knots: self.n + 1,
                };
                if let Some(slot) = self.log.get_mut(self.log_len) {
                    *slot = rec;
                    self.log_len += 1;
                }
                self.env.iteration(&rec);
                self.iteration += 1;
                // An intermediate stage that had converged but for a
                // violation ends once a full step has made the trajectory
                // feasible: the check's direction would pass (measured,
                // straight k_aggr 0.25, 0.5, 1: one direction fewer each,
                // same iterations; never on turn90)
                if !last_stage && within && gamma == 1.0 && value.smallest_margin >= 0.0 {
                    break;
                }
            }
            if last_stage {
                if value.smallest_margin > sp.delta || refinements >= s.max_refinements {
                    return Ok(value);
                }
                // a refinement: only delta shrinks
                refinements += 1;
                sp.delta *= s.delta_factor;
            } else {
                next_stage(sp, s, eps_final);
            }
            self.stage += 1;
            if mark {
                self.mark_violations();
            }
            value = self.revalue(sp);
        }
    }
}

/// The next barrier stage's parameters (SPEC 9, step 6): `eps` shrunk by
/// `eps_factor` but not below `eps_final`, `delta` by `delta_factor`.
fn next_stage(sp: &mut StageParams, s: &Settings, eps_final: f64) {
    sp.eps = (sp.eps * s.eps_factor).max(eps_final);
    sp.delta *= s.delta_factor;
}

/// Iterations taken first-order after a second-order direction was not
/// positive definite or uphill: the next attempt would most likely fail too,
/// and each failure costs a second-order derivative pass and sweep on top of
/// the first-order one. Measured on turn90, k_aggr 0, 0.25, 0.5, 0.75, 1:
/// 548, 481, 386, 445, 375 directions (345, 396, 300, 348, 276 iterations)
/// retrying at once; 399, 401, 326, 359, 343 (344, 366, 293, 327, 307) with
/// 4; 425, 396, 323, 380, 346 with 2. Straight never fails.
const SECOND_ORDER_BACKOFF: usize = 4;

/// How far (factor) a multiplier estimate may stray from its primal value `eps / z`.
const DUAL_BAND: f64 = 1e3;

/// Initial length of the feasibility phase's window \[s\].
const FEASIBILITY_WINDOW: f64 = 10.0;

/// Shortest window \[s\] on which a warm start's violations are repaired
/// (see `Pronto::repair_window`).
const REPAIR_WINDOW: f64 = 3.0;

/// Relative extra room given to a bound the initial state forces into
/// violation, beyond the least violation the feasibility phase found.
const SHIFT_MARGIN: f64 = 0.01;

const _: () = assert!(NC <= 32, "violation masks are u32");

impl Settings {
    /// Checks every setting's range; the error names the field as in the
    /// scenario files' `[solver]` section.
    pub fn validate(&self) -> Result<(), InputError> {
        let check = |field: &'static str, v: f64, ok: bool, allowed: &'static str| {
            if v.is_finite() && ok {
                Ok(())
            } else {
                Err(InputError {
                    field,
                    value: v,
                    allowed,
                })
            }
        };
        let pos = |field: &'static str, v: f64| check(field, v, v > 0.0, "a finite number > 0");
        check(
            "solver.max_iterations",
            self.max_iterations as f64,
            self.max_iterations > 0,
            "at least 1",
        )?;
        if self.max_time.is_nan() || self.max_time <= 0.0 {
            return Err(InputError {
                field: "solver.max_time_s",
                value: self.max_time,
                allowed: "a number > 0 (infinite: no limit)",
            });
        }
        pos("solver.tolerance", self.tolerance)?;
        pos("solver.stage_tolerance", self.stage_tolerance)?;
        pos("solver.feasibility_tolerance", self.feasibility_tolerance)?;
        let c = self.armijo_c;
        check(
            "solver.armijo_c",
            c,
            c > 0.0 && c < 0.5,
            "0 < armijo_c < 0.5",
        )?;
        let b = self.armijo_beta;
        check(
            "solver.armijo_beta",
            b,
            b > 0.0 && b < 1.0,
            "0 < armijo_beta < 1",
        )?;
        pos("solver.eps_initial", self.eps_initial)?;
        let e = self.eps_final;
        check(
            "solver.eps_final",
            e,
            e > 0.0 && e <= self.eps_initial,
            "0 < eps_final <= eps_initial",
        )?;
        let f = self.eps_factor;
        check(
            "solver.eps_factor",
            f,
            f > 0.0 && f < 1.0,
            "0 < eps_factor < 1",
        )?;
        pos("solver.delta_initial", self.delta_initial)?;
        let d = self.delta_factor;
        check(
            "solver.delta_factor",
            d,
            d > 0.0 && d <= 1.0,
            "0 < delta_factor <= 1",
        )?;
        pos("solver.kappa", self.kappa)?;
        pos("solver.violation_weight", self.violation_weight)?;
        pos(
            "solver.feasibility_tracking_scale",
            self.feasibility_tracking_scale,
        )?;
        pos("solver.feasibility_eps_final", self.feasibility_eps_final)?;
        Ok(())
    }
}

/// Solves `problem` with `settings` in `workspace`, reading the clock and
/// reporting progress through `env` (SPEC 9).
///
/// Starts from SPEC 8's initial trajectory, or with `settings.warm_start`
/// from the trajectory in the workspace. If the initial state violates a
/// state constraint (turn90 starts above `v_max`), a feasibility phase first
/// finds the least violation the dynamics allow (tracking weighted down,
/// violated state constraints elastic), and the optimisation then keeps those
/// constraints within that violation. On return the workspace holds the best
/// trajectory found, whatever the status.
pub fn solve(
    problem: &Problem,
    settings: &Settings,
    workspace: &mut Workspace<'_>,
    env: &mut dyn Environment,
) -> Outcome {
    let t0 = env.now();
    let mut out = Outcome {
        status: Status::Converged,
        iterations: 0,
        feasibility_iterations: 0,
        stages: 0,
        cost: f64::NAN,
        barrier: f64::NAN,
        decrement: f64::NAN,
        eps: settings.eps_initial,
        delta: settings.delta_initial,
        elapsed: 0.0,
        timing: Timing::default(),
    };
    let n = problem.steps;
    if workspace.knots.len() < n + 1 {
        out.status = Status::InvalidSetup("workspace has fewer knots than the problem");
        return out;
    }
    if let Err(e) = settings.validate() {
        out.status = Status::InvalidSetup(e.field);
        return out;
    }
    workspace.used = n + 1;
    workspace.log_len = 0;
    let s = settings;
    let mut solver = Pronto::new(problem, settings, workspace, env, t0);
    solver.set_desired();
    let warm = s.warm_start && solver.project_stored();
    if warm {
        solver.accept();
    } else {
        cold_start(&mut solver);
    }

    let mut sp = StageParams {
        eps: s.eps_initial,
        delta: s.delta_initial,
        kappa: s.kappa,
        rho: s.violation_weight,
        tracking_scale: 1.0,
    };
    let mut result = Ok(());
    let forced = forced_violation(problem, s.kappa);
    // the knots hold the margins and costs of the trajectory the
    // continuation starts from
    let mut evaluated = false;
    if warm && !forced {
        // A feasible warm start is near the solution of this problem: resume
        // at the last barrier stage, with delta inside the smallest margin so
        // the barrier starts in its log branch. Resuming there from an
        // infeasible one costs more than a cold start: at the last stage's
        // small eps a violation is cheap until delta shrinks, and then stiff
        // (measured: 2 to 5 times the cold iterations). A disturbance of the
        // initial state mostly violates constraints in the first seconds (2 m
        // and 1 m/s: the load factor, in 3.3 s): repaired on a short window,
        // the warm start is feasible again. Otherwise (or if that fails) the
        // whole continuation runs.
        let mut margin = solver.evaluate(&sp, false).smallest_margin;
        if let Some(window) = solver.repair_window().filter(|_| margin <= 0.0) {
            match solver.repair(window, &sp) {
                Ok(m) => margin = m,
                Err(st @ (Status::IterationLimit | Status::TimeLimit)) => result = Err(st),
                Err(_) => {}
            }
            out.feasibility_iterations = solver.iteration;
        }
        if margin > 0.0 && result.is_ok() {
            evaluated = true;
            sp.eps = s.eps_final;
            sp.delta = (0.5 * margin).min(s.delta_initial);
            // the knots' gains projected the warm start (after a repair: the
            // window's last regulator, the plan's beyond it); the last stage
            // keeps them (measured, 2 m and 1 m/s: same iterations, a
            // regulator sweep fewer)
            solver.regulator = Some((solver.stage, n));
        }
    }
    if forced {
        // Feasibility phase on a window from the start that grows until the
        // trajectory has recovered at its end: the violation the initial
        // state forces is a transient, and a short window is cheap and well
        // conditioned.
        let mut window = ((FEASIBILITY_WINDOW / problem.dt) as usize).clamp(1, n);
        loop {
            let r = solver.window_phase(window, &sp, s.feasibility_tracking_scale);
            if let Err(st) = r {
                result = Err(st);
                break;
            }
            if window >= n || !solver.violated_at(window) {
                break;
            }
            window = (2 * window).min(n);
        }
        out.feasibility_iterations = solver.iteration;
        if result.is_ok() {
            solver.shift_bounds(window);
        }
        // beyond the window, continue as the initial trajectory does (also
        // when a budget ended the phase: the result must be a trajectory)
        let u0 = initial_inputs(&problem.model, &problem.uav0);
        solver.roll_from(window, &u0);
    }
    if forced {
        // The optimisation resumes the continuation at its second stage: at
        // eps_initial the barrier is so soft against tracking that the
        // trajectory the feasibility phase left against the constraints
        // flies out of them (turn90 k_aggr 0.5 after that stage: airspeed_max
        // violated on 669 knots, thrust_min on 264), for the next stages to
        // pull back. Measured, turn90 k_aggr 0, 0.25, 0.5, 0.75, 1: 560, 599,
        // 518, 633, 563 iterations from eps_initial; 345, 396, 300, 348, 276
        // from the second stage; same costs. A cold start (straight) is
        // better off at eps_initial (11, 10, 9, 15, 18 against 12, 12, 11,
        // 13, 19).
        next_stage(&mut sp, s, s.eps_final);
    }
    let mut finished = None;
    if result.is_ok() {
        solver.phase = 2;
        let tolerances = (s.stage_tolerance, s.tolerance);
        let value = if evaluated {
            solver.revalue(&sp)
        } else {
            solver.evaluate(&sp, false)
        };
        match solver.continuation(&mut sp, value, s.eps_final, tolerances, false) {
            Ok(v) => finished = Some(v),
            Err(st) => result = Err(st),
        }
    }
    if let Err(st) = result {
        out.status = st;
    }
    // the continuation ends with the value of the trajectory it leaves
    let value = finished.unwrap_or_else(|| solver.evaluate(&sp, false));
    out.iterations = solver.iteration;
    out.stages = solver.stage + 1;
    out.cost = value.cost;
    out.barrier = value.barrier;
    out.decrement = solver.decrement;
    out.eps = sp.eps;
    out.delta = sp.delta;
    out.elapsed = solver.elapsed();
    out.timing = solver.timing;
    workspace.log_len = solver.log_len;
    out
}

/// Whether the initial state violates a state constraint (which then cannot
/// be met at the first knots).
fn forced_violation(problem: &Problem, kappa: f64) -> bool {
    let x: [f64; NX] = problem.x0.into();
    let margins = problem.margins(KnotKind::Interior, &x, &[0.0; NU], kappa, &[0.0; NC]);
    margins
        .iter()
        .zip(CONSTRAINTS.iter())
        .any(|(z, info)| !info.involves_input && matches!(z, Some(z) if *z < 0.0))
}

/// SPEC 8's initial trajectory into the workspace.
fn cold_start(solver: &mut Pronto<'_, '_, '_>) {
    let p = solver.p;
    let u0 = initial_inputs(&p.model, &p.uav0);
    let knots = &mut *solver.knots;
    roll(&p.model, &p.x0, &u0, p.dt, solver.n, |k, x, u| {
        if let Some(kn) = knots.get_mut(k) {
            kn.x = *x;
            kn.u = *u;
        }
    });
}

#[cfg(test)]
#[allow(clippy::indexing_slicing, clippy::unwrap_used, clippy::panic)]
mod tests {
    extern crate std;
    use super::*;
    use crate::scenario::Scenario;
    use std::vec;

    /// The straight `k_aggr = 0.5` plan, solved.
    fn plan() -> (Problem, vec::Vec<Knot>) {
        let p = Problem::new(&Scenario::straight(), 0.5).unwrap();
        let mut plan = vec![Knot::default(); p.knots()];
        let mut ws = Workspace::new(&mut plan, &mut []);
        assert_eq!(
            solve(&p, &Settings::default(), &mut ws, &mut Silent).status,
            Status::Converged
        );
        (p, plan)
    }

    /// Knots into the plan at which the replans start (one second).
    const AHEAD: usize = 10;

    /// The plan's problem [`AHEAD`] knots in, from 2 m higher and 1 m/s
    /// slower than planned.
    fn higher_and_slower(p: &Problem, plan: &[Knot]) -> Problem {
        let mut x = plan[AHEAD].x;
        x[crate::model::state::EZ] -= 2.0;
        x[crate::model::state::EV] -= 1.0;
        p.advance(AHEAD, &x).unwrap()
    }

    /// Replanning's shift moves each knot whole (state, input, regulator
    /// gain, the last direction's linearisation and cost model) `shift`
    /// knots earlier and holds the last one.
    #[test]
    fn shift_moves_states_inputs_gains_and_cost_models() {
        let mut knots = vec![Knot::default(); 5];
        for (k, kn) in knots.iter_mut().enumerate() {
            let f = k as f64 + 1.0;
            kn.x = State::repeat(f);
            kn.u = Input::repeat(-f);
            kn.k_reg = Gain::repeat(10.0 * f);
            kn.a = JacX::repeat(2.0 * f);
            kn.w_xx = JacX::repeat(3.0 * f);
            kn.grad_u = Input::repeat(4.0 * f);
        }
        Workspace::new(&mut knots, &mut []).shift(2);
        for (k, kn) in knots.iter().enumerate() {
            let f = (k + 2).min(4) as f64 + 1.0;
            assert_eq!(kn.x, State::repeat(f), "knot {k}");
            assert_eq!(kn.u, Input::repeat(-f), "knot {k}");
            assert_eq!(kn.k_reg, Gain::repeat(10.0 * f), "knot {k}");
            assert_eq!(kn.a, JacX::repeat(2.0 * f), "knot {k}");
            assert_eq!(kn.w_xx, JacX::repeat(3.0 * f), "knot {k}");
            assert_eq!(kn.grad_u, Input::repeat(4.0 * f), "knot {k}");
        }
    }

    /// A repair whose stored cost model is not positive definite (the sweep
    /// fails: the window ends in the problem's terminal cost) or is finite
    /// but wrong (the horizon's iterations correct the window's end) still
    /// reaches the replan's optimum.
    #[test]
    fn a_repair_survives_a_bad_stored_cost_model() {
        let (p, plan) = plan();
        let p2 = higher_and_slower(&p, &plan);
        let mut log = vec![IterationRecord::default(); 4000];
        let warm = Settings {
            warm_start: true,
            ..Settings::default()
        };
        let mut costs = vec![];
        for scale in [None, Some(-1e6), Some(1e6)] {
            let mut knots = plan.clone();
            let mut ws = Workspace::new(&mut knots, &mut log);
            ws.shift(AHEAD);
            if let Some(scale) = scale {
                for kn in ws.knots_mut() {
                    kn.w_xx = JacX::identity() * scale;
                }
            }
            let out = solve(&p2, &warm, &mut ws, &mut Silent);
            assert_eq!(out.status, Status::Converged, "{scale:?}: {out:?}");
            assert!(out.feasibility_iterations > 0, "{scale:?}: {out:?}");
            costs.push(out.cost);
        }
        for c in &costs[1..] {
            assert!((c - costs[0]).abs() < 1e-6 * costs[0], "{costs:?}");
        }
    }

    /// Runs `f` on a solver holding the [`higher_and_slower`] replan's warm
    /// start: the shifted plan projected from the new initial state and
    /// made the current trajectory, as [`solve`] starts one.
    fn with_projected_warm_start(f: impl FnOnce(&mut Pronto<'_, '_, '_>, &Problem)) {
        let (p, mut knots) = plan();
        let p2 = higher_and_slower(&p, &knots);
        let settings = Settings {
            warm_start: true,
            ..Settings::default()
        };
        let mut ws = Workspace::new(&mut knots, &mut []);
        ws.shift(AHEAD);
        let mut env = Silent;
        let mut solver = Pronto::new(&p2, &settings, &mut ws, &mut env, None);
        solver.set_desired();
        assert!(solver.project_stored());
        solver.accept();
        f(&mut solver, &p2);
    }

    /// A repair whose stored tail no longer projects from the repaired
    /// window's end (here: its gains blow the projection up) leaves a
    /// trajectory all the same, the window's with SPEC 8's initial inputs
    /// rolled out beyond it, and reports the warm start infeasible.
    #[test]
    fn a_repair_whose_tail_does_not_project_leaves_a_trajectory() {
        with_projected_warm_start(|solver, p2| {
            let s = solver.s;
            let sp = StageParams {
                eps: s.eps_initial,
                delta: s.delta_initial,
                kappa: s.kappa,
                rho: s.violation_weight,
                tracking_scale: 1.0,
            };
            assert!(solver.evaluate(&sp, false).smallest_margin < 0.0);
            let window = solver.repair_window().unwrap();
            let n = solver.n;
            for kn in &mut solver.knots[window + 1..n] {
                kn.k_reg = Gain::repeat(1e300);
            }
            assert_eq!(solver.repair(window, &sp), Ok(f64::NEG_INFINITY));
            let knots = &solver.knots[..=n];
            assert_eq!(knots[0].x, p2.x0);
            let gap = crate::solution::dynamics_gap(p2, knots);
            assert!(gap < 1e-9, "gap {gap:e}");
            let u0 = initial_inputs(&p2.model, &p2.uav0);
            assert!(knots[window..n].iter().all(|kn| kn.u == u0));
        });
    }

    /// The value a stage change computes from the kept margins and costs is
    /// the full evaluation's to the bit, after the stage parameters and the
    /// elastic marks changed and a trial (a rejected step's) was evaluated
    /// in between.
    #[test]
    fn revalue_from_the_kept_margins_is_the_evaluation() {
        with_projected_warm_start(|solver, _| {
            let sp = StageParams {
                eps: 1e-2,
                delta: 1e-3,
                kappa: solver.s.kappa,
                rho: solver.s.violation_weight,
                tracking_scale: 1e-3,
            };
            let before = solver.evaluate(&sp, false);
            // this warm start violates constraints near its start
            assert!(before.smallest_margin < 0.0);
            assert!(solver.project(0.5));
            let trial = solver.evaluate(&sp, true);
            assert_ne!(trial.cost, before.cost);
            solver.mark_violations();
            assert!(solver.knots.iter().any(|kn| kn.rel.mask != 0));
            let next = StageParams {
                eps: 1e-4,
                delta: 4e-7,
                tracking_scale: 1.0,
                ..sp
            };
            let kept = solver.revalue(&next);
            let full = solver.evaluate(&next, false);
            assert_ne!(kept.merit, before.merit);
            assert_ne!(kept.smallest_margin, before.smallest_margin);
            for (a, b) in [
                (kept.cost, full.cost),
                (kept.barrier, full.barrier),
                (kept.merit, full.merit),
                (kept.worst_violation, full.worst_violation),
                (kept.smallest_margin, full.smallest_margin),
            ] {
                assert_eq!(a.to_bits(), b.to_bits());
            }
        });
    }

    /// After a feasibility phase on a window, the check for a violation at
    /// its end (which grows the window) reads the kept margins and agrees
    /// with the state constraints computed afresh there: turn90 starts over
    /// `airspeed_max` for about 2 s, so a 0.5 s window ends violated and a
    /// 10 s one (the solver's first) does not.
    #[test]
    fn the_window_end_check_agrees_with_the_constraints() {
        let p = Problem::new(&Scenario::turn90(), 0.5).unwrap();
        let settings = Settings::default();
        for (seconds, violated) in [(0.5, true), (FEASIBILITY_WINDOW, false)] {
            let mut knots = vec![Knot::default(); p.knots()];
            let mut ws = Workspace::new(&mut knots, &mut []);
            let mut env = Silent;
            let mut solver = Pronto::new(&p, &settings, &mut ws, &mut env, None);
            solver.set_desired();
            cold_start(&mut solver);
            let sp = StageParams {
                eps: settings.eps_initial,
                delta: settings.delta_initial,
                kappa: settings.kappa,
                rho: settings.violation_weight,
                tracking_scale: 1.0,
            };
            let window = (seconds / p.dt) as usize;
            solver
                .window_phase(window, &sp, settings.feasibility_tracking_scale)
                .unwrap();
            let kn = &solver.knots[window];
            let fresh = p.margins(
                KnotKind::Terminal,
                &kn.x.into(),
                &kn.u.into(),
                settings.kappa,
                &kn.rel.shift,
            );
            let fresh = fresh.iter().any(|z| matches!(z, Some(z) if *z < 0.0));
            assert_eq!(solver.violated_at(window), violated, "{seconds} s");
            assert_eq!(fresh, violated, "{seconds} s");
        }
    }

    /// A direction along a trajectory whose Jacobians are not finite at two
    /// knots reports a linearisation failure at the first of them, on one
    /// thread or two (where the pass may stop before the first is reached).
    #[test]
    fn non_finite_jacobians_fail_the_direction_at_the_first_bad_knot() {
        let (p, mut plan) = plan();
        let settings = Settings::default();
        plan[400].x[crate::model::state::EV] = f64::NAN;
        plan[900].u[crate::model::input::LIFT] = f64::INFINITY;
        let sp = StageParams {
            eps: 1e-4,
            delta: 1e-6,
            kappa: 1.0,
            rho: 20.0,
            tracking_scale: 1.0,
        };
        let mut silent = Silent;
        let mut pool = crate::parallel::Pool::new(2).unwrap();
        let envs: [&mut dyn Environment; 2] = [&mut silent, &mut pool];
        for env in envs {
            let mut knots = plan.clone();
            let mut ws = Workspace::new(&mut knots, &mut []);
            let mut solver = Pronto::new(&p, &settings, &mut ws, env, None);
            let dir = solver.direction(&sp, Curvature::None, false);
            assert!(matches!(dir, Direction::Linearisation(400)));
            assert_eq!(solver.linearised, None);
        }
    }

    /// At a converged-ish point, the directional derivative and curvature
    /// of `g(gamma) = h(P(xi + gamma zeta))` match the LQ model's.
    #[test]
    fn newton_model_matches_finite_differences() {
        let sc = Scenario::straight();
        let p = Problem::new(&sc, 0.5).unwrap();
        let mut knots = vec![Knot::default(); p.knots()];
        let mut log = vec![IterationRecord::default(); 10];
        let settings = Settings {
            eps_final: 1e-2,
            ..Settings::default()
        };
        let mut ws = Workspace::new(&mut knots, &mut log);
        let _ = solve(&p, &settings, &mut ws, &mut Silent);
        let mut env = Silent;
        let mut solver = Pronto::new(&p, &settings, &mut ws, &mut env, None);
        let sp = StageParams {
            eps: 1e-3,
            delta: 0.5e-3,
            kappa: 1.0,
            rho: 20.0,
            tracking_scale: 1.0,
        };
        solver.linearise().unwrap();
        // multipliers at their primal values eps / z: the exact Newton model
        solver.evaluate(&sp, false);
        solver.reset_duals(&sp);
        let Direction::Found { dh } = solver.direction(&sp, Curvature::Full, true) else {
            panic!()
        };
        let g = |s: &mut Pronto, gamma: f64| {
            assert!(s.project(gamma));
            s.evaluate(&sp, true).merit
        };
        let h = 1e-4;
        let (gp, g0, gm) = (g(&mut solver, h), g(&mut solver, 0.0), g(&mut solver, -h));
        let d1 = (gp - gm) / (2.0 * h);
        let d2 = (gp - 2.0 * g0 + gm) / (h * h);
        std::eprintln!("dh {dh:e} fd {d1:e}; curvature -dh {:e} fd {d2:e}", -dh);
        assert!((d1 - dh).abs() < 1e-5 * dh.abs(), "{d1} vs {dh}");
        assert!((d2 + dh).abs() < 1e-3 * dh.abs(), "{d2} vs {}", -dh);
    }
}
