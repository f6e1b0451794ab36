//! Vehicle models: the coupled UAV/UGV error dynamics of model.md §4 (the model
//! the solver uses), the inertial UAV (model.md §2) and UGV (model.md §3) models it is
//! tested against, and the maps between the two coordinate sets.

use crate::ad::{Kernel, Scalar};
use crate::params::Uav;
use crate::path::Path;
use crate::wind::{air_data, airspeed_and_crab_cos, AirData, Wind};

/// Number of states `n` (model.md §4).
pub const NX: usize = 9;
/// Number of inputs `m` (model.md §4).
pub const NU: usize = 4;
/// Number of states and inputs together.
pub const NXU: usize = NX + NU;

/// State indices, in the order of model.md §4 (used everywhere: code, files, Python).
pub mod state {
    /// Longitudinal error `e_x` \[m\] (along the UGV velocity).
    pub const EX: usize = 0;
    /// Lateral error `e_y` \[m\] (to the right of the UGV velocity).
    pub const EY: usize = 1;
    /// Vertical error `e_z = z_A` \[m\] (down; -50 is 50 m above the ground).
    pub const EZ: usize = 2;
    /// Speed error `e_v = v_A - v_G` \[m/s\].
    pub const EV: usize = 3;
    /// Flight path angle `e_gamma = gamma_A` \[rad\].
    pub const EGAMMA: usize = 4;
    /// Course error `e_chi = chi_A - chi_G` \[rad\].
    pub const ECHI: usize = 5;
    /// Roll angle `e_phi = phi_A` \[rad\].
    pub const EPHI: usize = 6;
    /// UGV speed `v_G` \[m/s\].
    pub const VG: usize = 7;
    /// UGV arc length along its path `s_G` \[m\].
    pub const SG: usize = 8;
    /// Names, in order.
    pub const NAMES: [&str; super::NX] = [
        "e_x", "e_y", "e_z", "e_v", "e_gamma", "e_chi", "e_phi", "v_G", "s_G",
    ];
    /// Units, in order.
    pub const UNITS: [&str; super::NX] = ["m", "m", "m", "m/s", "rad", "rad", "rad", "m/s", "m"];
}

/// Input indices, in the order of model.md §4.
pub mod input {
    /// Thrust `u1` \[N\].
    pub const THRUST: usize = 0;
    /// Roll rate `u2` \[rad/s\].
    pub const ROLL_RATE: usize = 1;
    /// Lift coefficient `u3 = C_L` \[-\].
    pub const LIFT: usize = 2;
    /// UGV longitudinal acceleration `u4` \[m/s^2\].
    pub const ACCEL: usize = 3;
    /// Names, in order.
    pub const NAMES: [&str; super::NU] = ["u1", "u2", "u3", "u4"];
    /// Units, in order.
    pub const UNITS: [&str; super::NU] = ["N", "rad/s", "-", "m/s^2"];
}

/// Everything the dynamics depend on: the UAV, the wind, the UGV path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Model {
    /// UAV parameters.
    pub uav: Uav,
    /// Constant wind (NED) \[m/s\].
    pub wind: Wind,
    /// UGV path.
    pub path: Path,
}

/// Lift and drag \[N\] at airspeed `airspeed` \[m/s\] and lift coefficient `cl` (model.md §2).
pub fn lift_drag<S: Scalar>(uav: &Uav, airspeed: S, cl: S) -> (S, S) {
    let qs = airspeed.sq() * (0.5 * uav.air_density * uav.wing_area);
    let lift = qs * cl;
    let drag = qs * (cl.sq() * uav.drag_induced + uav.drag_zero_lift);
    (lift, drag)
}

/// Point-mass UAV accelerations (model.md §2) of the inertial model:
/// `(dv/dt, dgamma/dt, dchi/dt)` for ground speed `v`, flight path `gamma`,
/// course `chi`, roll `phi`, thrust `u1` and lift coefficient `u3`. The
/// error model evaluates the same kernel directly.
pub fn uav_rates<S: Scalar>(
    uav: &Uav,
    wind: &Wind,
    v: S,
    gamma: S,
    chi: S,
    phi: S,
    thrust: S,
    cl: S,
) -> (S, S, S) {
    let [dv, dgamma, dchi, _, _] =
        S::through(&PointMass { uav, wind }, [v, gamma, chi, phi, thrust, cl]);
    (dv, dgamma, dchi)
}

/// [`uav_rates`] as a [`Kernel`] of its six arguments: the error dynamics
/// call it with derivatives in all 13 states and inputs, of which it sees six.
/// Its results are the three rates and the flight path's sine and cosine,
/// which the kinematics need too.
struct PointMass<'a> {
    uav: &'a Uav,
    wind: &'a Wind,
}

impl Kernel<6, 5> for PointMass<'_> {
    fn eval<S: Scalar>(&self, [v, gamma, chi, phi, thrust, cl]: [S; 6]) -> [S; 5] {
        let uav = self.uav;
        let (sin_gamma, cos_gamma) = gamma.sin_cos();
        let (airspeed, crab_cos) =
            airspeed_and_crab_cos(v, chi.sin_cos(), (sin_gamma, cos_gamma), self.wind);
        let (lift, drag) = lift_drag(uav, airspeed, cl);
        let g = uav.gravity;
        let m = uav.mass;
        let (sin_phi, cos_phi) = phi.sin_cos();
        let dv = (thrust - drag) / m - sin_gamma * g;
        let dgamma = (lift * cos_phi / m - cos_gamma * g) / v;
        let dchi = lift * sin_phi * crab_cos / (v * cos_gamma * m);
        [dv, dgamma, dchi, sin_gamma, cos_gamma]
    }
}

impl Model {
    /// The coupled error dynamics `dx/dt = f(x, u)` of model.md §4.
    pub fn error_dynamics<S: Scalar>(&self, x: &[S; NX], u: &[S; NU]) -> [S; NX] {
        let [ex, ey, _ez, ev, egamma, echi, ephi, vg, sg] = *x;
        let [thrust, roll_rate, cl, accel] = *u;
        let (sigma, chi_g) = self.path.curvature_and_heading(sg);
        let v = ev + vg;
        let point_mass = PointMass {
            uav: &self.uav,
            wind: &self.wind,
        };
        let [dv, dgamma, dchi, sg, cg] =
            S::through(&point_mass, [v, egamma, echi + chi_g, ephi, thrust, cl]);
        let (sc, cc) = echi.sin_cos();
        [
            v * cc * cg - (S::cst(1.0) - sigma * ey) * vg,
            v * sc * cg - sigma * ex * vg,
            -(v * sg),
            dv - accel,
            dgamma,
            dchi - sigma * vg,
            roll_rate,
            accel,
            vg,
        ]
    }

    /// The wind triangle (model.md §2) in `wind` at the error state `x`: its
    /// ground speed `e_v + v_G`, course `e_chi + chi_G(s_G)` and flight
    /// path angle `e_gamma`.
    pub fn air_data_at<S: Scalar>(&self, x: &[S; NX], wind: &Wind) -> AirData<S> {
        let v = x[state::EV] + x[state::VG];
        let chi = x[state::ECHI] + self.path.heading(x[state::SG]);
        air_data(v, chi, x[state::EGAMMA], wind)
    }

    /// The inputs that give the error state `x` the same point-mass
    /// accelerations (model.md §2: the rates of ground speed and flight path)
    /// under `wind` as `u` gives under this model's wind: the same lift and
    /// the same thrust less drag. The lift coefficient scales with the
    /// inverse of the dynamic pressure, the thrust takes up the change in
    /// drag; roll rate and UGV acceleration are kept. The course rate then
    /// changes only through the crab angle's cosine. For replanning after
    /// the wind estimate changed (see [`crate::pronto::Workspace::retrim`]).
    /// Returns `u` itself where the new airspeed is not positive or a result
    /// is not finite.
    pub fn retrim(&self, wind: &Wind, x: &[f64; NX], u: &[f64; NU]) -> [f64; NU] {
        let planned = self.air_data_at(x, &self.wind).airspeed;
        let now = self.air_data_at(x, wind).airspeed;
        let cl = u[input::LIFT] * (planned / now).sq();
        let (_, drag_planned) = lift_drag(&self.uav, planned, u[input::LIFT]);
        let (_, drag_now) = lift_drag(&self.uav, now, cl);
        let thrust = u[input::THRUST] + (drag_now - drag_planned);
        if now > 0.0 && cl.is_finite() && thrust.is_finite() {
            let mut out = *u;
            out[input::LIFT] = cl;
            out[input::THRUST] = thrust;
            out
        } else {
            *u
        }
    }
}

/// Inertial UAV state (model.md §2), NED.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UavState {
    /// Position (north, east, down) \[m\].
    pub position: [f64; 3],
    /// Ground speed `v_A` \[m/s\].
    pub speed: f64,
    /// Flight path angle `gamma_A` \[rad\].
    pub flight_path: f64,
    /// Course `chi_A` \[rad\].
    pub course: f64,
    /// Roll `phi_A` \[rad\].
    pub roll: f64,
}

/// Inertial UGV state (model.md §3).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UgvState {
    /// Position (north, east) \[m\]; `z_G = 0`.
    pub position: [f64; 2],
    /// Speed `v_G` \[m/s\].
    pub speed: f64,
    /// Arc length along the path `s_G` \[m\].
    pub arc_length: f64,
}

impl Model {
    /// Inertial UAV dynamics (model.md §2) under thrust, roll rate, lift coefficient `u[0..3]`.
    pub fn uav_dynamics(&self, a: &UavState, u: &[f64; NU]) -> UavState {
        let (v, gamma, chi) = (a.speed, a.flight_path, a.course);
        let (dv, dgamma, dchi) = uav_rates(
            &self.uav,
            &self.wind,
            v,
            gamma,
            chi,
            a.roll,
            u[input::THRUST],
            u[input::LIFT],
        );
        let cg = libm::cos(gamma);
        UavState {
            position: [
                v * libm::cos(chi) * cg,
                v * libm::sin(chi) * cg,
                -v * libm::sin(gamma),
            ],
            speed: dv,
            flight_path: dgamma,
            course: dchi,
            roll: u[input::ROLL_RATE],
        }
    }

    /// Inertial UGV dynamics (model.md §3) under longitudinal acceleration `u[3]`.
    pub fn ugv_dynamics(&self, g: &UgvState, u: &[f64; NU]) -> UgvState {
        let chi = self.path.heading_at(g.arc_length);
        UgvState {
            position: [g.speed * libm::cos(chi), g.speed * libm::sin(chi)],
            speed: u[input::ACCEL],
            arc_length: g.speed,
        }
    }

    /// Maps inertial UAV and UGV states to the error state of model.md §4:
    /// `e = R_z(chi_G)^T (p_A - p_G)`. The course error `chi_A - chi_G`
    /// is taken in `[-pi, pi]` \[rad\]: a course of 358 deg and one of -2
    /// deg are the same flight, and the cost and the docking constraint
    /// compare the error with zero.
    pub fn to_error(&self, a: &UavState, g: &UgvState) -> [f64; NX] {
        let chi_g = self.path.heading_at(g.arc_length);
        let (c, s) = (libm::cos(chi_g), libm::sin(chi_g));
        let dn = a.position[0] - g.position[0];
        let de = a.position[1] - g.position[1];
        [
            c * dn + s * de,
            -s * dn + c * de,
            a.position[2],
            a.speed - g.speed,
            a.flight_path,
            principal_angle(a.course - chi_g),
            a.roll,
            g.speed,
            g.arc_length,
        ]
    }

    /// Maps an error state back to inertial UAV and UGV states, with the UGV
    /// position `p_G(s_G)` taken from the path.
    pub fn to_inertial(&self, x: &[f64; NX]) -> (UavState, UgvState) {
        let sg = x[state::SG];
        let pg = self.path.position(sg);
        let chi_g = self.path.heading_at(sg);
        let (c, s) = (libm::cos(chi_g), libm::sin(chi_g));
        let (ex, ey) = (x[state::EX], x[state::EY]);
        let uav = UavState {
            position: [
                pg[0] + c * ex - s * ey,
                pg[1] + s * ex + c * ey,
                x[state::EZ],
            ],
            speed: x[state::EV] + x[state::VG],
            flight_path: x[state::EGAMMA],
            course: x[state::ECHI] + chi_g,
            roll: x[state::EPHI],
        };
        let ugv = UgvState {
            position: pg,
            speed: x[state::VG],
            arc_length: sg,
        };
        (uav, ugv)
    }
}

/// `angle` \[rad\] moved by whole turns into `[-pi, pi]`; an angle already
/// there is returned as it is, to the bit (a non-finite one too).
pub fn principal_angle(angle: f64) -> f64 {
    use core::f64::consts::{PI, TAU};
    if (-PI..=PI).contains(&angle) || !angle.is_finite() {
        angle
    } else {
        angle - TAU * libm::round(angle / TAU)
    }
}
