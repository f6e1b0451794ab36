//! The ten constraints of model.md §5 as 17 scaled scalar constraints
//! `c_j(x, u) <= 0` (two-sided bounds split in two), each scaled so that
//! `-1` means "a full range away from the bound", with names, physical
//! values and violations in physical units.

use crate::ad::Scalar;
use crate::model::{input, lift_drag, state, Model, NU, NX};
use crate::params::Limits;

/// Number of scalar constraints.
pub const NC: usize = 17;

/// Static description of one scalar constraint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConstraintInfo {
    /// Name, e.g. `airspeed_max`.
    pub name: &'static str,
    /// The model.md §5 constraint it belongs to (1..=10).
    pub spec: u8,
    /// Physical unit of its violation.
    pub unit: &'static str,
    /// Whether it involves an input: applied at knots `0..N-1`; otherwise at
    /// knots `1..N` (the initial state is given; model.md §5).
    pub involves_input: bool,
    /// Whether the barrier reshapes its margin with `tanh` (solver.md §2):
    /// set for the strongly non-convex docking constraint.
    pub reshape: bool,
    /// The stacked `(x, u)` coordinates it depends on, as a bit mask (bit
    /// `i` is state `i`, bit `NX + i` input `i`): the sparsity of its
    /// gradient, whatever the wind and the path (tested against dual
    /// numbers in all 13 directions).
    pub depends: u32,
}

/// The bit mask of stacked `(x, u)` coordinates (see [`ConstraintInfo::depends`]).
const fn on(coordinates: &[usize]) -> u32 {
    let mut mask = 0;
    let mut i = 0;
    while i < coordinates.len() {
        mask |= 1 << coordinates[i];
        i += 1;
    }
    mask
}

const U: usize = NX;
/// What the airspeed depends on: ground speed, flight path and course (the
/// wind triangle, model.md §2), the course through the UGV heading `chi_G(s_G)`.
const AIRSPEED: &[usize] = &[state::EV, state::EGAMMA, state::ECHI, state::VG, state::SG];
const LOAD_FACTOR: &[usize] = &[
    state::EV,
    state::EGAMMA,
    state::ECHI,
    state::VG,
    state::SG,
    U + input::LIFT,
];

const fn info(
    name: &'static str,
    spec: u8,
    unit: &'static str,
    involves_input: bool,
    depends: &[usize],
) -> ConstraintInfo {
    ConstraintInfo {
        name,
        spec,
        unit,
        involves_input,
        reshape: false,
        depends: on(depends),
    }
}

/// The scalar constraints, in the order [`scaled`] returns them.
pub const CONSTRAINTS: [ConstraintInfo; NC] = [
    info("airspeed_min", 1, "m/s", false, AIRSPEED),
    info("airspeed_max", 1, "m/s", false, AIRSPEED),
    info("load_factor_min", 2, "-", true, LOAD_FACTOR),
    info("load_factor_max", 2, "-", true, LOAD_FACTOR),
    info("flight_path_min", 3, "rad", false, &[state::EGAMMA]),
    info("flight_path_max", 3, "rad", false, &[state::EGAMMA]),
    info("thrust_min", 4, "N", true, &[U + input::THRUST]),
    info("thrust_max", 4, "N", true, &[U + input::THRUST]),
    info("roll_min", 5, "rad", false, &[state::EPHI]),
    info("roll_max", 5, "rad", false, &[state::EPHI]),
    info("roll_rate_min", 6, "rad/s", true, &[U + input::ROLL_RATE]),
    info("roll_rate_max", 6, "rad/s", true, &[U + input::ROLL_RATE]),
    info("lift_coefficient_min", 7, "-", true, &[U + input::LIFT]),
    info("lift_coefficient_max", 7, "-", true, &[U + input::LIFT]),
    // the UGV's lateral acceleration v_G^2 sigma(s_G) and u4
    info(
        "friction_circle",
        8,
        "m/s^2",
        true,
        &[state::VG, state::SG, U + input::ACCEL],
    ),
    info("ground", 9, "m", false, &[state::EZ]),
    ConstraintInfo {
        name: "docking_alignment",
        spec: 10,
        unit: "rad",
        involves_input: false,
        reshape: true,
        depends: on(&[state::EX, state::EY, state::EZ, state::ECHI]),
    },
];

/// Physical quantities that the constraints bound (model.md §5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quantities<S> {
    /// Airspeed `v_a` \[m/s\].
    pub airspeed: S,
    /// Load factor `n_lf = L / (m g)` \[-\].
    pub load_factor: S,
    /// Crab angle `chi_A - psi_A` \[rad\].
    pub crab: S,
    /// UGV lateral acceleration `v_G^2 sigma(s_G)` \[m/s^2\].
    pub ugv_lateral_accel: S,
    /// Docking ratio `r = sum (e_i / ebar_i)^2` \[-\] (model.md §5, constraint 10).
    pub docking_ratio: S,
}

/// Computes the bounded physical quantities at `(x, u)`.
pub fn quantities<S: Scalar>(
    model: &Model,
    lim: &Limits,
    x: &[S; NX],
    u: &[S; NU],
) -> Quantities<S> {
    let sg = x[state::SG];
    let air = model.air_data_at(x, &model.wind);
    let (lift, _) = lift_drag(&model.uav, air.airspeed, u[input::LIFT]);
    let load_factor = lift / (model.uav.mass * model.uav.gravity);
    let ugv_lateral_accel = x[state::VG].sq() * model.path.curvature(sg);
    let docking_ratio = (x[state::EX] / lim.dock_x).sq()
        + (x[state::EY] / lim.dock_y).sq()
        + (x[state::EZ] / lim.dock_z).sq();
    Quantities {
        airspeed: air.airspeed,
        load_factor,
        crab: air.crab,
        ugv_lateral_accel,
        docking_ratio,
    }
}

/// A two-sided bound `lo <= q <= hi` as two scaled constraints `(lo - q, q - hi) / (hi - lo)`.
fn two_sided<S: Scalar>(q: S, lo: f64, hi: f64) -> (S, S) {
    let r = 1.0 / (hi - lo);
    ((-q + lo) * r, (q - hi) * r)
}

/// The 17 scaled constraints `c_j(x, u) <= 0` (model.md §5), in the order of [`CONSTRAINTS`].
pub fn scaled<S: Scalar>(model: &Model, lim: &Limits, x: &[S; NX], u: &[S; NU]) -> [S; NC] {
    let q = quantities(model, lim, x, u);
    let (va0, va1) = two_sided(q.airspeed, lim.airspeed_min, lim.airspeed_max);
    let (n0, n1) = two_sided(q.load_factor, lim.load_factor_min, lim.load_factor_max);
    let (g0, g1) = two_sided(x[state::EGAMMA], lim.flight_path_min, lim.flight_path_max);
    let (t0, t1) = two_sided(u[input::THRUST], 0.0, lim.thrust_max);
    let (p0, p1) = two_sided(x[state::EPHI], -lim.roll_max, lim.roll_max);
    let (r0, r1) = two_sided(u[input::ROLL_RATE], -lim.roll_rate_max, lim.roll_rate_max);
    let (l0, l1) = two_sided(
        u[input::LIFT],
        -lim.lift_coefficient_max,
        lim.lift_coefficient_max,
    );
    let a2 = lim.ugv_accel_max * lim.ugv_accel_max;
    let friction = (u[input::ACCEL].sq() + q.ugv_lateral_accel.sq()) / a2 - 1.0;
    let ground = x[state::EZ] / lim.ground_scale;
    // (e_chi / ebar_chi)^2 <= (1 + r)^2 divided through by (1 + r)^2, as
    // the friction circle is by a_max^2: a violation of one ebar_chi (1 + r)
    // then scales as 1, not as (1 + r)^2 (about 15 at 50 m up), which made
    // a real-time replan's barrier stiff enough to weave (docs/campaign.md)
    let docking = (x[state::ECHI] / ((q.docking_ratio + 1.0) * lim.dock_course)).sq() - 1.0;
    [
        va0, va1, n0, n1, g0, g1, t0, t1, p0, p1, r0, r1, l0, l1, friction, ground, docking,
    ]
}

/// Violation of each scalar constraint in its physical unit (0 when
/// satisfied), in the order of [`CONSTRAINTS`]: for example `v_a - v_max` \[m/s\],
/// `sqrt(u4^2 + a_lat^2) - a_max` \[m/s^2\], `abs(e_chi) - ebar_chi (1 + r)` \[rad\].
pub fn physical_violation(model: &Model, lim: &Limits, x: &[f64; NX], u: &[f64; NU]) -> [f64; NC] {
    let q = quantities(model, lim, x, u);
    let c = scaled(model, lim, x, u);
    let mut out = [0.0; NC];
    // Linear bounds: the scaled value times the range is the physical excess.
    let ranges = [
        lim.airspeed_max - lim.airspeed_min,
        lim.load_factor_max - lim.load_factor_min,
        lim.flight_path_max - lim.flight_path_min,
        lim.thrust_max,
        2.0 * lim.roll_max,
        2.0 * lim.roll_rate_max,
        2.0 * lim.lift_coefficient_max,
    ];
    for (k, range) in ranges.iter().enumerate() {
        for j in [2 * k, 2 * k + 1] {
            if let (Some(o), Some(cj)) = (out.get_mut(j), c.get(j)) {
                *o = cj * range;
            }
        }
    }
    let accel =
        libm::sqrt(u[input::ACCEL] * u[input::ACCEL] + q.ugv_lateral_accel * q.ugv_lateral_accel);
    out[14] = accel - lim.ugv_accel_max;
    out[15] = x[state::EZ];
    out[16] = libm::fabs(x[state::ECHI]) - lim.dock_course * (1.0 + q.docking_ratio);
    for o in out.iter_mut() {
        // NaN stays NaN: a non-finite state is a violation, never "satisfied".
        if *o < 0.0 {
            *o = 0.0;
        }
    }
    out
}
