//! How the solver runs: [`Settings`], validated beside their fields.

use crate::validate::{check, positive, InputError};

/// Which second derivatives a second-order search direction uses
/// (solver.md §3). Every level keeps the tracking cost's Hessian and the
/// barrier's Gauss-Newton term `beta'' grad z grad z^T`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Curvature {
    /// Nothing more: every direction is first-order (Gauss-Newton).
    None,
    /// Plus the constraints' curvature `beta' hess z`: the exact Hessian of
    /// each knot's cost. It recovers Newton's iteration savings at a
    /// fraction of the cost, as the RK4 Hessian is the expensive part
    /// (solver.md §3).
    Cost,
    /// Plus the costate-weighted RK4 Hessian `sum_i lambda_i hess F_i`:
    /// PRONTO's Newton direction, quadratically convergent.
    Full,
}

/// The trajectory a cold solve starts from (solver.md §1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Initial {
    /// The initial trajectory of model.md §8: the UAV straight and level
    /// on its initial course, the UGV at constant speed along its road.
    Straight,
    /// The desired curve (model.md §7) projected onto the dynamics by the
    /// regulator linearised along it: the UAV follows the UGV's road and
    /// the desired descent. Falls back to [`Initial::Straight`] where the
    /// projection leaves the finite numbers.
    Projected,
}

/// Solver settings (solver.md). Defaults serve both scenarios and every `k_aggr`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Iteration budget (Newton iterations over all stages).
    pub max_iterations: usize,
    /// Wall-clock budget \[s\], read through [`Environment::now`](super::Environment::now); infinite: none.
    pub max_time: f64,
    /// Stop the last stage when the Newton decrement `-Dh zeta` is below
    /// `tolerance * max(1, |h|)`.
    pub tolerance: f64,
    /// The same, for the intermediate stages: they only need to bring the
    /// trajectory near the next stage's solution (solver.md §2).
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
    /// unit of scaled violation and second; see
    /// [`StageParams`](crate::problem::StageParams).
    pub violation_weight: f64,
    /// Tracking-cost multiplier in the feasibility phase (solver.md §4).
    pub feasibility_tracking_scale: f64,
    /// Final barrier weight of the feasibility phase.
    pub feasibility_eps_final: f64,
    /// Most extra stages at the final `eps` that shrink `delta` until it is
    /// below every margin (solver.md §2).
    pub max_refinements: usize,
    /// The second-order terms the search directions carry when they are
    /// second-order (solver.md §3); see [`Curvature`]. Unless it is
    /// [`Curvature::None`], a stage of a solve whose full steps make slow
    /// progress (3 in a row, each cutting the decrement by less than half)
    /// takes [`Curvature::Full`] for the rest of the stage.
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
    /// with it if it has any, see [`Workspace::shift`](super::Workspace::shift))
    /// instead of the initial trajectory of model.md §8, and, if that
    /// projection is feasible, at the last barrier stage instead of
    /// `eps_initial` (replanning: the stored trajectory solves a nearby
    /// problem). A projection that violates constraints only near its start
    /// (a disturbance of the initial state) is first repaired by a
    /// feasibility phase on a short window from the start (counted in
    /// [`Outcome::feasibility_iterations`](super::Outcome::feasibility_iterations));
    /// one that is still infeasible, or violates constraints further on,
    /// runs the whole continuation. If the new initial state violates a
    /// state constraint, the feasibility phase runs first as in a cold
    /// start (solver.md §7).
    pub warm_start: bool,
    /// The trajectory a cold solve starts from (not a warm start).
    pub initial: Initial,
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
            initial: Initial::Projected,
        }
    }
}

impl Settings {
    /// Checks every setting's range; the error names the field as in the
    /// scenario files' `[solver]` section.
    pub fn validate(&self) -> Result<(), InputError> {
        let n = self.max_iterations;
        check("solver.max_iterations", n as f64, n > 0, "at least 1")?;
        if self.max_time.is_nan() || self.max_time <= 0.0 {
            return Err(InputError {
                field: "solver.max_time_s",
                index: None,
                value: self.max_time,
                allowed: "a number > 0 (infinite: no limit)",
            });
        }
        positive("solver.tolerance", self.tolerance)?;
        positive("solver.stage_tolerance", self.stage_tolerance)?;
        positive("solver.feasibility_tolerance", self.feasibility_tolerance)?;
        let (c, b) = (self.armijo_c, self.armijo_beta);
        check(
            "solver.armijo_c",
            c,
            c > 0.0 && c < 0.5,
            "0 < armijo_c < 0.5",
        )?;
        check(
            "solver.armijo_beta",
            b,
            b > 0.0 && b < 1.0,
            "0 < armijo_beta < 1",
        )?;
        positive("solver.eps_initial", self.eps_initial)?;
        let e = self.eps_final;
        let allowed = "0 < eps_final <= eps_initial";
        check(
            "solver.eps_final",
            e,
            e > 0.0 && e <= self.eps_initial,
            allowed,
        )?;
        let f = self.eps_factor;
        check(
            "solver.eps_factor",
            f,
            f > 0.0 && f < 1.0,
            "0 < eps_factor < 1",
        )?;
        positive("solver.delta_initial", self.delta_initial)?;
        let d = self.delta_factor;
        let allowed = "0 < delta_factor <= 1";
        check("solver.delta_factor", d, d > 0.0 && d <= 1.0, allowed)?;
        positive("solver.kappa", self.kappa)?;
        positive("solver.violation_weight", self.violation_weight)?;
        let ts = self.feasibility_tracking_scale;
        positive("solver.feasibility_tracking_scale", ts)?;
        positive("solver.feasibility_eps_final", self.feasibility_eps_final)
    }
}
