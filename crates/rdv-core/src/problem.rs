//! The discretised optimal control problem of model.md §6 and 9 for one scenario
//! and aggressiveness index: dynamics, desired curve, weights, constraints,
//! grid; validated so that nothing non-finite or out of range reaches the
//! solver.

use crate::ad::{Colouring, Dual, Scalar};
use crate::barrier::{relaxed_log_slopes, relaxed_log_split, reshape, NegLogSum};
use crate::constraints::{scaled, ConstraintInfo, CONSTRAINTS, NC};
use crate::desired::{desired, CurveCursor, Descent};
use crate::model::{input, state, Model, UavState, NU, NX, NXU};
use crate::params::Limits;
use crate::rk4::{seed_coordinates, stack, HessXU, Input, State};
use crate::scenario::{Scenario, Weights};
use crate::validate::{check, finite, InputError};

/// The discretised optimal control problem (model.md §6, §9) for one scenario and `k_aggr`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Problem {
    /// Dynamics.
    pub model: Model,
    /// Limits (the constraints of model.md §5).
    pub limits: Limits,
    /// The descent `k_aggr` selects, and with it the desired curve (model.md §7).
    pub descent: Descent,
    /// Cost and regulator weights.
    pub weights: Weights,
    /// Initial UAV state (inertial).
    pub uav0: UavState,
    /// Initial UGV speed \[m/s\].
    pub ugv_speed0: f64,
    /// Time step `dt` \[s\].
    pub dt: f64,
    /// Time of knot 0 on the scenario's clock \[s\] (0, or later for a
    /// replan, see [`Problem::advance`]).
    pub start_time: f64,
    /// Number of steps `N`; knots are `0..=N` at `t_k = start_time + k dt`.
    pub steps: usize,
    /// Initial error state `x0`.
    pub x0: State,
}

/// The stacked `(x, u)` coordinates the margins depend on nonlinearly; the
/// others (roll, thrust, roll rate) enter every margin linearly (tested
/// against second-order duals in all 13 directions).
const MARGINS_NONLINEAR: [usize; 10] = [
    state::EX,
    state::EY,
    state::EZ,
    state::EV,
    state::EGAMMA,
    state::ECHI,
    state::VG,
    state::SG,
    NX + input::LIFT,
    NX + input::ACCEL,
];

/// Each constraint's dependency mask, [`ConstraintInfo::depends`].
const DEPENDS: [u32; NC] = {
    let mut d = [0; NC];
    let mut j = 0;
    while j < NC {
        d[j] = CONSTRAINTS[j].depends;
        j += 1;
    }
    d
};

/// The stacked `(x, u)` coordinates coloured so that one compressed dual
/// pass gives every margin's gradient: 6 directions for the 13 coordinates
/// (no margin depends on more than the load factor's six).
const MARGIN_COLOURING: Colouring<NXU> = Colouring::greedy(&DEPENDS);
const MARGIN_COLOURS: usize = MARGIN_COLOURING.colours;

/// A constraint's coordinates (the first `len` of `coords`, increasing) and
/// the compressed direction each one's derivative is read from. A row's
/// coordinates have distinct colours, so there are at most
/// [`MARGIN_COLOURS`].
#[derive(Clone, Copy)]
struct Support {
    coords: [usize; MARGIN_COLOURS],
    directions: [usize; MARGIN_COLOURS],
    len: usize,
}

/// [`Support`] of every constraint, from [`DEPENDS`] and [`MARGIN_COLOURING`].
const SUPPORT: [Support; NC] = {
    let empty = Support {
        coords: [0; MARGIN_COLOURS],
        directions: [0; MARGIN_COLOURS],
        len: 0,
    };
    let mut out = [empty; NC];
    let mut j = 0;
    while j < NC {
        let mut c = 0;
        while c < NXU {
            if DEPENDS[j] & (1 << c) != 0 {
                let m = out[j].len;
                out[j].coords[m] = c;
                out[j].directions[m] = MARGIN_COLOURING.colour[c];
                out[j].len = m + 1;
            }
            c += 1;
        }
        j += 1;
    }
    out
};

/// Which knot a cost term belongs to (model.md §5, §9): which constraints apply.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KnotKind {
    /// Knot 0: the state is given; only input constraints apply.
    First,
    /// Knots `1..N-1`: all constraints.
    Interior,
    /// Knot `N`: terminal cost; only state constraints apply.
    Terminal,
}

impl KnotKind {
    /// Whether constraint `info` applies at this kind of knot.
    pub fn applies(self, involves_input: bool) -> bool {
        match self {
            KnotKind::First => involves_input,
            KnotKind::Interior => true,
            KnotKind::Terminal => !involves_input,
        }
    }
}

/// Parameters of one continuation stage (solver.md §2).
///
/// Constraints are barred by solver.md §2's relaxed barrier of weight `eps` and
/// relaxation `delta`, except those marked violated in a knot's
/// [`Relaxation`] mask during the solver's feasibility phase: those get the
/// [`elastic`](crate::barrier::elastic) barrier, whose pull is bounded by
/// `rho`; see there for why.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StageParams {
    /// Barrier weight `eps`.
    pub eps: f64,
    /// Relaxation `delta` (0: pure log barrier).
    pub delta: f64,
    /// Margin reshaping steepness `kappa` for constraints flagged `reshape`.
    pub kappa: f64,
    /// Largest pull of a marked constraint's elastic barrier, per unit of
    /// scaled violation and second.
    pub rho: f64,
    /// Multiplier of the tracking cost (1 for the problem itself; small in
    /// the feasibility phase).
    pub tracking_scale: f64,
}

impl StageParams {
    /// Barrier's first two derivatives in the margin `z` of constraint `j`
    /// under violation mask `mask`, weight included (as [`Self::evaluate`]).
    pub fn slopes(&self, j: usize, mask: u32, z: f64) -> (f64, f64) {
        if mask & (1 << j) != 0 {
            let (_, d1, d2) = crate::barrier::elastic(z, self.eps, self.rho);
            (d1, d2)
        } else {
            let (d1, d2) = relaxed_log_slopes(z, self.delta);
            (self.eps * d1, self.eps * d2)
        }
    }

    /// Barrier value and first two derivatives in the margin `z` of
    /// constraint `j` under violation mask `mask`, weight included, the
    /// value as `rest - eps ln(arg)`: `(arg, rest, d1, d2)` (see
    /// [`crate::barrier::relaxed_log_split`]).
    #[inline]
    pub fn evaluate(&self, j: usize, mask: u32, z: f64) -> (f64, f64, f64, f64) {
        if mask & (1 << j) != 0 {
            let (v, d1, d2) = crate::barrier::elastic(z, self.eps, self.rho);
            (1.0, v, d1, d2)
        } else {
            let (arg, rest) = relaxed_log_split(z, self.delta);
            let (d1, d2) = relaxed_log_slopes(z, self.delta);
            (arg, self.eps * rest, self.eps * d1, self.eps * d2)
        }
    }
}

/// How the constraints of one knot are relaxed while solving: which are in
/// elastic mode (bit `j` of `mask`), and by how much each scaled bound is
/// moved out (`c_j <= shift_j`) because the initial state forces its violation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Relaxation {
    /// Constraints in elastic mode.
    pub mask: u32,
    /// Scaled bound shifts (0: the constraint as stated).
    pub shift: [f64; NC],
}

/// The margin `z = -(c - shift)` of a scaled constraint value `c`,
/// reshaped where `info` says so (solver.md §2).
fn margin<S: Scalar>(c: S, shift: f64, info: &ConstraintInfo, kappa: f64) -> S {
    let z = -(c - shift);
    if info.reshape {
        reshape(z, kappa)
    } else {
        z
    }
}

impl Problem {
    /// Builds the problem for `scenario` and aggressiveness index `k_aggr`,
    /// rejecting any non-finite or out-of-range input with the field named.
    pub fn new(scenario: &Scenario, k_aggr: f64) -> Result<Self, InputError> {
        let descent = crate::validate::scenario_descent(scenario, k_aggr)?;
        let model = scenario.model();
        let x0 = State::from(model.to_error(&scenario.uav0, &scenario.ugv0()));
        Ok(Self {
            model,
            limits: scenario.limits,
            descent,
            weights: scenario.weights,
            uav0: scenario.uav0,
            ugv_speed0: scenario.ugv_speed0,
            dt: scenario.dt,
            start_time: 0.0,
            steps: scenario.steps_for(&descent),
            x0,
        })
    }

    /// The same problem `steps` knots later, from the (measured) error state
    /// `x0` at that time: what a receding-horizon replan solves. The horizon
    /// keeps its end; the desired curve keeps its clock.
    pub fn advance(&self, steps: usize, x0: &State) -> Result<Self, InputError> {
        check(
            "advance steps",
            steps as f64,
            steps < self.steps,
            "fewer than the problem's steps",
        )?;
        for (v, name) in x0.iter().zip(crate::model::state::NAMES.iter()) {
            finite(name, *v)?;
        }
        let (uav0, ugv0) = self.model.to_inertial(&(*x0).into());
        Ok(Self {
            start_time: self.start_time + steps as f64 * self.dt,
            steps: self.steps - steps,
            x0: *x0,
            uav0,
            ugv_speed0: ugv0.speed,
            ..*self
        })
    }

    /// Number of knots `N + 1`.
    pub fn knots(&self) -> usize {
        self.steps + 1
    }

    /// Time of knot `k` on the scenario's clock \[s\].
    pub fn time(&self, k: usize) -> f64 {
        self.start_time + k as f64 * self.dt
    }

    /// The knot kind of knot `k`.
    pub fn kind(&self, k: usize) -> KnotKind {
        if k == 0 {
            KnotKind::First
        } else if k >= self.steps {
            KnotKind::Terminal
        } else {
            KnotKind::Interior
        }
    }

    /// Desired state and input at knot time `t` \[s\] (model.md §7).
    pub fn desired(&self, t: f64) -> (State, Input) {
        self.desired_from(&mut CurveCursor::default(), t)
    }

    /// [`Problem::desired`] from `cursor`: at increasing times, each
    /// integrates on from the last ([`Descent::progress_from`]); the same
    /// bits.
    pub fn desired_from(&self, cursor: &mut CurveCursor, t: f64) -> (State, Input) {
        let (x, u) = desired(&self.model, &self.descent, cursor, t);
        (State::from(x), Input::from(u))
    }

    /// Tracking cost term at a knot, generic: `dt l_k` (solver.md) for knots
    /// before `N`, and the terminal `m(x_N)` at `N`. `(xd, ud)` is the desired
    /// state and input of the knot.
    pub fn tracking<S: Scalar>(
        &self,
        kind: KnotKind,
        x: &[S; NX],
        u: &[S; NU],
        xd: &State,
        ud: &Input,
    ) -> S {
        let w = &self.weights;
        let mut acc = S::cst(0.0);
        match kind {
            KnotKind::Terminal => {
                for i in 0..NX {
                    acc = acc + (x[i] - xd[i]).sq() * (0.5 * w.p1[i]);
                }
            }
            _ => {
                for i in 0..NX {
                    acc = acc + (x[i] - xd[i]).sq() * (0.5 * w.q[i] * self.dt);
                }
                for i in 0..NU {
                    acc = acc + (u[i] - ud[i]).sq() * (0.5 * w.r[i] * self.dt);
                }
            }
        }
        acc
    }

    /// Margins `z_j = -(c_j - shift_j)` of the constraints that apply at a knot of `kind`
    /// (reshaped where flagged), generic; non-applying ones are `None`.
    pub fn margins<S: Scalar>(
        &self,
        kind: KnotKind,
        x: &[S; NX],
        u: &[S; NU],
        kappa: f64,
        shift: &[f64; NC],
    ) -> [Option<S>; NC] {
        let c = scaled(&self.model, &self.limits, x, u);
        core::array::from_fn(|j| {
            let info = CONSTRAINTS[j];
            if kind.applies(info.involves_input) {
                Some(margin(c[j], shift[j], &info, kappa))
            } else {
                None
            }
        })
    }

    /// `sum_j w_j z_j` over the margins (as [`Self::margins`]) with
    /// weight `w_j`; a zero weight leaves its margin out (use it for the
    /// constraints that do not apply at the knot).
    pub fn weighted_margins<S: Scalar>(
        &self,
        x: &[S; NX],
        u: &[S; NU],
        kappa: f64,
        shift: &[f64; NC],
        weights: &[f64; NC],
    ) -> S {
        let c = scaled(&self.model, &self.limits, x, u);
        let mut acc = S::cst(0.0);
        for (((cj, info), s), w) in c.iter().zip(CONSTRAINTS.iter()).zip(shift).zip(weights) {
            if *w != 0.0 {
                acc = acc + margin(*cj, *s, info, kappa) * *w;
            }
        }
        acc
    }

    /// Barrier term `dt sum_j eps_j beta_delta_j(z_j)` at a knot, generic.
    pub fn barrier<S: Scalar>(
        &self,
        kind: KnotKind,
        x: &[S; NX],
        u: &[S; NU],
        b: &StageParams,
        rel: &Relaxation,
    ) -> S {
        self.barrier_of(&self.margins(kind, x, u, b.kappa, &rel.shift), b, rel)
    }

    /// [`Self::barrier`] from the knot's margins (as [`Self::margins`] gives them).
    pub fn barrier_of<S: Scalar>(
        &self,
        margins: &[Option<S>; NC],
        b: &StageParams,
        rel: &Relaxation,
    ) -> S {
        let mut acc = S::cst(0.0);
        let mut logs = NegLogSum::default();
        for (j, z) in margins.iter().enumerate() {
            if let Some(z) = z {
                let (arg, rest, d1, d2) = b.evaluate(j, rel.mask, z.re());
                logs.add(arg);
                acc = acc + z.chain(rest, d1, d2);
            }
        }
        (acc + S::cst(b.eps * logs.value())) * self.dt
    }

    /// Gradient and Hessian over `(x, u)` of the knot's total cost (scaled
    /// tracking plus barrier). With `gauss_newton`, the barrier Hessian keeps only
    /// `beta'' grad z grad z^T` (positive semidefinite), the first-order
    /// direction of solver.md §3. With `duals`, the curvature of a
    /// log-branch margin is `lambda_j / z_j` (primal-dual, see
    /// [`crate::pronto`]) instead of `eps / z_j^2`.
    pub fn cost_derivatives(
        &self,
        kind: KnotKind,
        x: &State,
        u: &Input,
        xd: &State,
        ud: &Input,
        b: &StageParams,
        rel: &Relaxation,
        duals: Option<&[f64; NC]>,
        gauss_newton: bool,
    ) -> ([f64; NXU], HessXU) {
        let (mut g, mut h) = self.tracking_derivatives(kind, x, u, xd, ud, b.tracking_scale);
        self.add_barrier_derivatives(kind, x, u, b, rel, duals, gauss_newton, &mut g, &mut h);
        (g, h)
    }

    /// The tracking part of [`Self::cost_derivatives`], times `tracking_scale`:
    /// gradient and (diagonal) Hessian over `(x, u)`.
    fn tracking_derivatives(
        &self,
        kind: KnotKind,
        x: &State,
        u: &Input,
        xd: &State,
        ud: &Input,
        ts: f64,
    ) -> ([f64; NXU], HessXU) {
        let w = &self.weights;
        let mut g = [0.0; NXU];
        let mut h = HessXU::zeros();
        match kind {
            KnotKind::Terminal => {
                for i in 0..NX {
                    g[i] = ts * w.p1[i] * (x[i] - xd[i]);
                    h[(i, i)] = ts * w.p1[i];
                }
            }
            _ => {
                for i in 0..NX {
                    g[i] = ts * w.q[i] * self.dt * (x[i] - xd[i]);
                    h[(i, i)] = ts * w.q[i] * self.dt;
                }
                for i in 0..NU {
                    g[NX + i] = ts * w.r[i] * self.dt * (u[i] - ud[i]);
                    h[(NX + i, NX + i)] = ts * w.r[i] * self.dt;
                }
            }
        }
        (g, h)
    }

    /// Adds the barrier's gradient and Hessian at `(x, u)` (options as in
    /// [`Self::cost_derivatives`]) to `g` and to the upper triangle of `h`,
    /// then makes `h` symmetric from its upper triangle, in place (no copy
    /// of the 13 x 13 Hessian): [`Self::cost_derivatives`] starts from the
    /// tracking terms, a window's end from a model of the cost beyond it.
    pub fn add_barrier_derivatives(
        &self,
        kind: KnotKind,
        x: &State,
        u: &Input,
        b: &StageParams,
        rel: &Relaxation,
        duals: Option<&[f64; NC]>,
        gauss_newton: bool,
        g: &mut [f64; NXU],
        h: &mut HessXU,
    ) {
        // barrier: dt (beta' grad z + beta'' grad z grad z^T + beta' hess z);
        // first-order duals give the first two terms, compressed: each
        // coordinate seeds its colour's direction
        let colour = &MARGIN_COLOURING.colour;
        let xs: [Dual<MARGIN_COLOURS>; NX] = core::array::from_fn(|i| Dual::var(x[i], colour[i]));
        let us: [Dual<MARGIN_COLOURS>; NU] =
            core::array::from_fn(|i| Dual::var(u[i], colour[NX + i]));
        let margins = self.margins(kind, &xs, &us, b.kappa, &rel.shift);
        let mut slopes = [0.0; NC];
        for (((j, z), slope), support) in margins
            .iter()
            .enumerate()
            .zip(slopes.iter_mut())
            .zip(SUPPORT.iter())
        {
            let Some(z) = z else { continue };
            let (d1, mut d2) = b.slopes(j, rel.mask, z.v);
            if let Some(l) = duals.and_then(|d| d.get(j)) {
                if rel.mask & (1 << j) == 0 && z.v > b.delta && *l > 0.0 {
                    d2 = l / z.v;
                }
            }
            *slope = self.dt * d1;
            // the margin's gradient over the (at most six) coordinates it
            // depends on, in increasing order
            let grad = support
                .directions
                .map(|k| z.g.get(k).copied().unwrap_or(0.0));
            let coords = support.coords.get(..support.len).unwrap_or(&[]);
            for (a, (&r, &zr)) in coords.iter().zip(&grad).enumerate() {
                g[r] += self.dt * d1 * zr;
                let s = self.dt * d2 * zr;
                for (&c, &zc) in coords.iter().zip(&grad).skip(a) {
                    h[(r, c)] += s * zc;
                }
            }
        }
        if !gauss_newton {
            // the margins' curvature, sum_j dt beta'_j hess z_j: the Hessian
            // of one weighted sum, over the coordinates the margins are
            // nonlinear in (second-order duals in 10 directions, not 13)
            let (xs, us) = seed_coordinates(&stack(x, u), &MARGINS_NONLINEAR);
            let curvature = self.weighted_margins(&xs, &us, b.kappa, &rel.shift, &slopes);
            for (m, &r) in MARGINS_NONLINEAR.iter().enumerate() {
                for (n, &c) in MARGINS_NONLINEAR.iter().enumerate().skip(m) {
                    h[(r, c)] += curvature.hess(m, n);
                }
            }
        }
        for r in 0..NXU {
            for c in 0..r {
                h[(r, c)] = h[(c, r)];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn margin_colouring_separates_every_constraint_in_six_directions() {
        assert!(MARGIN_COLOURING.separates(&DEPENDS));
        // the load factor depends on six coordinates: no fewer colours can do
        assert_eq!(MARGIN_COLOURS, 6);
        assert!(MARGIN_COLOURING.colour.iter().all(|&c| c < MARGIN_COLOURS));
        // each support lists its constraint's coordinates, increasing, with
        // their colours
        for (sup, deps) in SUPPORT.iter().zip(DEPENDS) {
            assert_eq!(sup.len, deps.count_ones() as usize);
            let coords = &sup.coords[..sup.len];
            assert!(coords.windows(2).all(|w| w[0] < w[1]));
            assert!(coords.iter().all(|&c| deps & (1 << c) != 0));
            for (c, d) in coords.iter().zip(sup.directions) {
                assert_eq!(d, MARGIN_COLOURING.colour[*c]);
            }
        }
    }
}
