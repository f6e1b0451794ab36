//! Vehicle parameters and operating limits (model.md §2, §3, §5), with the paper's
//! "Zagi" flying wing and UGV values as defaults.

/// Standard gravity used throughout \[m/s^2\] (model.md §2).
pub const GRAVITY: f64 = 9.81;

/// Aerodynamic and mass properties of the UAV (model.md §2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Uav {
    /// Mass `m` \[kg\].
    pub mass: f64,
    /// Wing reference area `S` \[m^2\].
    pub wing_area: f64,
    /// Zero-lift drag coefficient `C_D0` \[-\].
    pub drag_zero_lift: f64,
    /// Induced-drag factor `k_DL` in `C_D = C_D0 + k_DL C_L^2` \[-\].
    pub drag_induced: f64,
    /// Air density `rho` \[kg/m^3\].
    pub air_density: f64,
    /// Gravitational acceleration `g` \[m/s^2\].
    pub gravity: f64,
}

impl Default for Uav {
    /// The Zagi flying wing of the paper (model.md §2).
    fn default() -> Self {
        Self {
            mass: 1.56,
            wing_area: 0.2589,
            drag_zero_lift: 0.01631,
            drag_induced: 0.04525,
            air_density: 1.225,
            gravity: GRAVITY,
        }
    }
}

/// Operating limits of both vehicles and the docking tolerances (model.md §2, §3, §5).
///
/// Angles in radians, speeds in m/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Minimum airspeed `v_min` \[m/s\].
    pub airspeed_min: f64,
    /// Maximum airspeed `v_max` \[m/s\].
    pub airspeed_max: f64,
    /// Minimum load factor `n_min` \[-\].
    pub load_factor_min: f64,
    /// Maximum load factor `n_max` \[-\].
    pub load_factor_max: f64,
    /// Minimum flight path angle `gamma_min` \[rad\].
    pub flight_path_min: f64,
    /// Maximum flight path angle `gamma_max` \[rad\].
    pub flight_path_max: f64,
    /// Maximum thrust `u1_max` \[N\] (minimum is 0).
    pub thrust_max: f64,
    /// Maximum absolute roll `phi_max` \[rad\].
    pub roll_max: f64,
    /// Maximum absolute roll rate `u2_max` \[rad/s\].
    pub roll_rate_max: f64,
    /// Maximum absolute lift coefficient `u3_max` \[-\].
    pub lift_coefficient_max: f64,
    /// UGV friction-circle radius `a_max` \[m/s^2\] (model.md §3).
    pub ugv_accel_max: f64,
    /// Length that scales the no-ground-collision constraint `e_z <= 0` \[m\]:
    /// 10 m, so that the rendezvous threshold of model.md §7 (0.1 m) is 1 % of it.
    pub ground_scale: f64,
    /// Docking tolerance `ebar_x` \[m\] (model.md §5, constraint 10).
    pub dock_x: f64,
    /// Docking tolerance `ebar_y` \[m\].
    pub dock_y: f64,
    /// Docking tolerance `ebar_z` \[m\].
    pub dock_z: f64,
    /// Docking course tolerance `ebar_chi` \[rad\].
    pub dock_course: f64,
}

impl Default for Limits {
    /// The paper's limits (model.md §2, §3, §5).
    fn default() -> Self {
        let deg = core::f64::consts::PI / 180.0;
        Self {
            airspeed_min: 12.0,
            airspeed_max: 20.0,
            load_factor_min: 0.95,
            load_factor_max: 1.05,
            flight_path_min: -6.0 * deg,
            flight_path_max: 10.0 * deg,
            thrust_max: 2.0,
            roll_max: 24.0 * deg,
            roll_rate_max: 5.0 * deg,
            lift_coefficient_max: 0.7,
            ugv_accel_max: 3.0,
            ground_scale: 10.0,
            dock_x: 30.0,
            dock_y: 30.0,
            dock_z: 30.0,
            dock_course: 2.0 * deg,
        }
    }
}
