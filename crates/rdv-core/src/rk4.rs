//! One classical Runge-Kutta step `x_{k+1} = F(x_k, u_k)` of the error
//! dynamics with zero-order-hold input (solver.md), with its exact Jacobians
//! and the costate-weighted Hessian `sum_i lambda_i d2F_i/d(x,u)^2`.

use crate::ad::{Dual, Dual2, Scalar};
use crate::model::{input, state, Model, NU, NX, NXU};
use nalgebra::{SMatrix, SVector};

/// State vector (model.md §4 order).
pub type State = SVector<f64, NX>;
/// Input vector (model.md §4 order).
pub type Input = SVector<f64, NU>;
/// `dF/dx`.
pub type JacX = SMatrix<f64, NX, NX>;
/// `dF/du`.
pub type JacU = SMatrix<f64, NX, NU>;
/// A Hessian over the stacked `(x, u)`.
pub type HessXU = SMatrix<f64, NXU, NXU>;

/// One RK4 step of length `dt` \[s\] from `x` under constant `u`, generic over the scalar.
pub fn step_generic<S: Scalar>(model: &Model, x: &[S; NX], u: &[S; NU], dt: f64) -> [S; NX] {
    let axpy = |a: &[S; NX], h: f64, k: &[S; NX]| -> [S; NX] {
        let mut o = *a;
        for (oi, ki) in o.iter_mut().zip(k.iter()) {
            *oi = *oi + *ki * h;
        }
        o
    };
    let k1 = model.error_dynamics(x, u);
    let k2 = model.error_dynamics(&axpy(x, 0.5 * dt, &k1), u);
    let k3 = model.error_dynamics(&axpy(x, 0.5 * dt, &k2), u);
    let k4 = model.error_dynamics(&axpy(x, dt, &k3), u);
    let mut out = *x;
    for i in 0..NX {
        out[i] = out[i] + (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * (dt / 6.0);
    }
    out
}

fn seed<S: Scalar>(x: &State, u: &Input, var: impl Fn(f64, usize) -> S) -> ([S; NX], [S; NU]) {
    let xs = core::array::from_fn(|i| var(x[i], i));
    let us = core::array::from_fn(|i| var(u[i], NX + i));
    (xs, us)
}

/// The stacked `y = (x, u)`.
pub(crate) fn stack(x: &State, u: &Input) -> [f64; NXU] {
    core::array::from_fn(|i| if i < NX { x[i] } else { u[i - NX] })
}

/// `(x, u)` from a stacked `y` as second-order duals in the `M` directions
/// `coords` (stacked indices, in that order); the other coordinates are
/// constants. For formulas that are nonlinear in only some coordinates.
pub(crate) fn seed_coordinates<const M: usize>(
    y: &[f64; NXU],
    coords: &[usize; M],
) -> ([Dual2<M>; NX], [Dual2<M>; NU]) {
    let mut xs: [Dual2<M>; NX] = core::array::from_fn(|i| Dual2::cst(y[i]));
    let mut us: [Dual2<M>; NU] = core::array::from_fn(|i| Dual2::cst(y[NX + i]));
    for (m, &idx) in coords.iter().enumerate() {
        if let Some(v) = xs.get_mut(idx) {
            *v = Dual2::var(y[idx], m);
        } else if let Some(v) = us.get_mut(idx - NX) {
            *v = Dual2::var(y[idx], m);
        }
    }
    (xs, us)
}

/// `F(x, u)`: one RK4 step.
pub fn step(model: &Model, x: &State, u: &Input, dt: f64) -> State {
    let xs: [f64; NX] = core::array::from_fn(|i| x[i]);
    let us: [f64; NU] = core::array::from_fn(|i| u[i]);
    State::from(step_generic(model, &xs, &us, dt))
}

/// `F(x, u)` with `A = dF/dx` and `B = dF/du`.
pub fn step_jacobian(model: &Model, x: &State, u: &Input, dt: f64) -> (State, JacX, JacU) {
    let (xs, us) = seed(x, u, Dual::<NXU>::var);
    let f = step_generic(model, &xs, &us, dt);
    let mut a = JacX::zeros();
    let mut b = JacU::zeros();
    let mut v = State::zeros();
    for (i, fi) in f.iter().enumerate() {
        v[i] = fi.v;
        for j in 0..NX {
            a[(i, j)] = fi.g[j];
        }
        for j in 0..NU {
            b[(i, j)] = fi.g[NX + j];
        }
    }
    (v, a, b)
}

/// Where the error dynamics are nonlinear: the stacked `(x, u)` indices
/// that `f` depends on nonlinearly. The others (`e_z`, thrust, roll rate, UGV
/// acceleration) enter `f` linearly with constant coefficients (model.md §4),
/// which [`f_second_order`] adds analytically.
const NONLINEAR: [usize; 9] = [
    state::EX,
    state::EY,
    state::EV,
    state::EGAMMA,
    state::ECHI,
    state::EPHI,
    state::VG,
    state::SG,
    NX + input::LIFT,
];
const NL: usize = NONLINEAR.len();

/// The upper triangle of a symmetric `NL x NL` matrix, row by row.
const NP: usize = NL * (NL + 1) / 2;
type Packed = [f64; NP];

/// `f(y)` at a stacked `y = (x, u)` and its Jacobian over all of `y`;
/// each component's Hessian over the [`NONLINEAR`] coordinates goes into
/// `hess`, packed ([`Packed`]: the step stores four stages of them).
fn f_second_order(
    model: &Model,
    y: &[f64; NXU],
    hess: &mut [Packed; NX],
) -> ([f64; NX], SMatrix<f64, NX, NXU>) {
    let (xs, us) = seed_coordinates(y, &NONLINEAR);
    let f = model.error_dynamics(&xs, &us);
    let mut val = [0.0; NX];
    let mut jac = SMatrix::<f64, NX, NXU>::zeros();
    for ((i, fi), hi) in f.iter().enumerate().zip(hess.iter_mut()) {
        val[i] = fi.v;
        for (m, &idx) in NONLINEAR.iter().enumerate() {
            jac[(i, idx)] = fi.g[m];
        }
        let upper =
            fi.h.iter()
                .enumerate()
                .flat_map(|(r, row)| row.iter().skip(r));
        for (p, h) in hi.iter_mut().zip(upper) {
            *p = *h;
        }
    }
    // the linear inputs (model.md §4): de_v/dt = (u1 - D)/m - g sin(gamma) - u4,
    // de_phi/dt = u2, dv_G/dt = u4
    jac[(state::EV, NX + input::THRUST)] = 1.0 / model.uav.mass;
    jac[(state::EPHI, NX + input::ROLL_RATE)] = 1.0;
    jac[(state::EV, NX + input::ACCEL)] = -1.0;
    jac[(state::VG, NX + input::ACCEL)] = 1.0;
    (val, jac)
}

/// `M = sum_j w_j d2f_j/dy_nl^2` over the [`NONLINEAR`] coordinates, from
/// the components' packed Hessians.
fn weighted_stage_hessian(hess: &[Packed; NX], w: &State) -> SMatrix<f64, NL, NL> {
    let mut acc = [0.0; NP];
    for (hj, wj) in hess.iter().zip(w.iter()) {
        if *wj != 0.0 {
            for (a, h) in acc.iter_mut().zip(hj) {
                *a += wj * h;
            }
        }
    }
    let mut m = SMatrix::<f64, NL, NL>::zeros();
    let mut packed = acc.iter();
    for r in 0..NL {
        for col in r..NL {
            let v = packed.next().copied().unwrap_or(0.0);
            m[(r, col)] = v;
            m[(col, r)] = v;
        }
    }
    m
}

/// `F(x, u)`, its Jacobians, and the costate-weighted Hessian
/// `H = sum_i lambda_i d2F_i/d(x,u)^2` over the stacked `(x, u)` (solver.md §3).
///
/// Stage by stage: each RK4 stage `k_i = f(s_i)`, `s_i = y + c_i dt k_{i-1}`,
/// gets its exact second derivatives over the coordinates `f` is nonlinear
/// in, and the chain rule assembles `H = sum_i S_i^T M_i S_i` with
/// `S_i = ds_i/dy` and `M_i` the stage Hessians weighted by the adjoint of
/// `lambda` through the later stages. Exact, and about twice as fast as
/// carrying second-order duals in all 13 directions through the step.
pub fn step_hessian(
    model: &Model,
    x: &State,
    u: &Input,
    dt: f64,
    lambda: &State,
) -> (State, JacX, JacU, HessXU) {
    type Jac = SMatrix<f64, NX, NXU>;
    let y = stack(x, u);
    let c = [0.0, 0.5 * dt, 0.5 * dt, dt];
    let b = [dt / 6.0, dt / 3.0, dt / 3.0, dt / 6.0];
    let mut s_mats = [HessXU::identity(); 4];
    let mut jacs = [Jac::zeros(); 4];
    let mut hessians = [[[0.0; NP]; NX]; 4];
    let mut f_acc = State::zeros();
    let mut d_acc = Jac::zeros();
    let mut k_prev = [0.0; NX];
    let mut dk_prev = Jac::zeros();
    for (i, ((s_mat, jac), hess)) in s_mats
        .iter_mut()
        .zip(&mut jacs)
        .zip(&mut hessians)
        .enumerate()
    {
        let mut si = y;
        if i > 0 {
            for r in 0..NX {
                si[r] += c[i] * k_prev[r];
                for col in 0..NXU {
                    s_mat[(r, col)] += c[i] * dk_prev[(r, col)];
                }
            }
        }
        let (k, j) = f_second_order(model, &si, hess);
        let dk = j * *s_mat;
        for r in 0..NX {
            f_acc[r] += b[i] * k[r];
        }
        d_acc += dk * b[i];
        *jac = j;
        k_prev = k;
        dk_prev = dk;
    }
    let v = x + f_acc;
    let a = JacX::identity() + d_acc.fixed_view::<NX, NX>(0, 0);
    let bm: JacU = d_acc.fixed_view::<NX, NU>(0, NX).into_owned();
    // adjoint weights on each stage, last to first
    let mut weights = [State::zeros(); 4];
    let mut w = lambda * b[3];
    weights[3] = w;
    for i in (0..3).rev() {
        let back = jacs[i + 1].transpose() * w;
        w = lambda * b[i] + back.fixed_rows::<NX>(0) * c[i + 1];
        weights[i] = w;
    }
    let mut h = HessXU::zeros();
    for ((s_mat, hess), w) in s_mats.iter().zip(&hessians).zip(&weights) {
        let m = weighted_stage_hessian(hess, w);
        // rows of S_i at the nonlinear coordinates
        let mut s_nl = SMatrix::<f64, NL, NXU>::zeros();
        for (r, &idx) in NONLINEAR.iter().enumerate() {
            s_nl.set_row(r, &s_mat.row(idx));
        }
        h += s_nl.transpose() * m * s_nl;
    }
    (v, a, bm, h)
}

/// Reference implementation of [`step_hessian`]: second-order duals in all
/// 13 directions carried through the whole step (slower; used by tests).
pub fn step_hessian_reference(
    model: &Model,
    x: &State,
    u: &Input,
    dt: f64,
    lambda: &State,
) -> (State, JacX, JacU, HessXU) {
    let (xs, us) = seed(x, u, Dual2::<NXU>::var);
    let f = step_generic(model, &xs, &us, dt);
    let mut a = JacX::zeros();
    let mut b = JacU::zeros();
    let mut v = State::zeros();
    let mut h = HessXU::zeros();
    for (i, fi) in f.iter().enumerate() {
        v[i] = fi.v;
        for j in 0..NX {
            a[(i, j)] = fi.g[j];
        }
        for j in 0..NU {
            b[(i, j)] = fi.g[NX + j];
        }
        let li = lambda[i];
        for r in 0..NXU {
            for c in r..NXU {
                h[(r, c)] += li * fi.h[r][c];
            }
        }
    }
    for r in 0..NXU {
        for c in 0..r {
            h[(r, c)] = h[(c, r)];
        }
    }
    (v, a, b, h)
}
