//! The true vehicles (model.md §10): the point-mass UAV of model.md §2 in
//! the true wind, integrated by RK4 at the simulation step with the wind
//! held over the step, and the UGV on its path, whose acceleration follows
//! its command through a first-order lag with a disturbance.

use rdv_core::model::{input, Model, UavState, UgvState, NX};
use rdv_core::rk4::Input;
use rdv_core::wind::Wind;

/// How the true UGV follows its command.
#[derive(Clone, Debug, PartialEq)]
pub struct UgvResponse {
    /// The lag of its acceleration behind the command \[s\].
    pub lag: f64,
    /// The disturbance's standard deviation \[m/s^2\] (a first-order
    /// Gauss-Markov acceleration).
    pub noise: f64,
    /// The disturbance's time constant \[s\].
    pub noise_time: f64,
    /// Faults: an acceleration added to the command over a time window.
    pub faults: Vec<AccelFault>,
}

impl Default for UgvResponse {
    fn default() -> Self {
        Self {
            lag: 0.3,
            noise: 0.05,
            noise_time: 2.0,
            faults: Vec::new(),
        }
    }
}

/// An acceleration \[m/s^2\] added to the UGV's command from `start` for
/// `duration` \[s\] (negative: braking harder than commanded).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AccelFault {
    /// Start \[s\].
    pub start: f64,
    /// Duration \[s\].
    pub duration: f64,
    /// The added acceleration \[m/s^2\].
    pub accel: f64,
}

/// The true state of both vehicles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth {
    /// The UAV (inertial, NED).
    pub uav: UavState,
    /// The UGV's arc length along its path \[m\].
    pub ugv_arc: f64,
    /// The UGV's speed \[m/s\].
    pub ugv_speed: f64,
    /// The UGV's true acceleration \[m/s^2\].
    pub ugv_accel: f64,
    /// The UGV's acceleration disturbance \[m/s^2\].
    pub ugv_disturbance: f64,
}

impl Truth {
    /// The UGV's inertial state (its position from the path).
    pub fn ugv(&self, model: &Model) -> UgvState {
        UgvState {
            position: model.path.position(self.ugv_arc),
            speed: self.ugv_speed,
            arc_length: self.ugv_arc,
        }
    }

    /// The error state of model.md §4.
    pub fn error_state(&self, model: &Model) -> [f64; NX] {
        model.to_error(&self.uav, &self.ugv(model))
    }

    /// Advances both vehicles by `dt` \[s\] under the inputs `u` in the wind
    /// `wind` (held over the step), with the UGV's response `ugv`, a fault
    /// acceleration `fault` \[m/s^2\] and the step's unit normal `draw` for
    /// its disturbance.
    pub fn step(
        &mut self,
        model: &Model,
        wind: &Wind,
        u: &Input,
        dt: f64,
        ugv: &UgvResponse,
        (fault, draw): (f64, f64),
    ) {
        let m = Model {
            wind: *wind,
            ..*model
        };
        let uu: [f64; 4] = (*u).into();
        let f = |a: &UavState| m.uav_dynamics(a, &uu);
        let add = |a: &UavState, d: &UavState, h: f64| UavState {
            position: [
                a.position[0] + h * d.position[0],
                a.position[1] + h * d.position[1],
                a.position[2] + h * d.position[2],
            ],
            speed: a.speed + h * d.speed,
            flight_path: a.flight_path + h * d.flight_path,
            course: a.course + h * d.course,
            roll: a.roll + h * d.roll,
        };
        let a0 = self.uav;
        let k1 = f(&a0);
        let k2 = f(&add(&a0, &k1, 0.5 * dt));
        let k3 = f(&add(&a0, &k2, 0.5 * dt));
        let k4 = f(&add(&a0, &k3, dt));
        let mut next = a0;
        for (i, p) in next.position.iter_mut().enumerate() {
            *p += dt / 6.0
                * (k1.position[i] + 2.0 * (k2.position[i] + k3.position[i]) + k4.position[i]);
        }
        let comb = |a: f64, b: f64, c: f64, d: f64| dt / 6.0 * (a + 2.0 * (b + c) + d);
        next.speed += comb(k1.speed, k2.speed, k3.speed, k4.speed);
        next.flight_path += comb(
            k1.flight_path,
            k2.flight_path,
            k3.flight_path,
            k4.flight_path,
        );
        next.course += comb(k1.course, k2.course, k3.course, k4.course);
        next.roll += comb(k1.roll, k2.roll, k3.roll, k4.roll);
        self.uav = next;
        // the UGV: the disturbance, then the lagged acceleration, exactly
        let a = libm::exp(-dt / ugv.noise_time.max(1e-9));
        self.ugv_disturbance =
            a * self.ugv_disturbance + ugv.noise * libm::sqrt(1.0 - a * a) * draw;
        let command = uu[input::ACCEL] + fault + self.ugv_disturbance;
        let b = libm::exp(-dt / ugv.lag.max(1e-9));
        let before = self.ugv_accel;
        self.ugv_accel = command + (before - command) * b;
        let mean = 0.5 * (before + self.ugv_accel);
        self.ugv_arc += dt * (self.ugv_speed + 0.5 * dt * mean);
        self.ugv_speed += dt * mean;
    }
}
