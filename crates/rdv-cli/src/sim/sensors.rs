//! What the onboard loop sees of the truth (model.md §10): positions,
//! velocities and roll with white noise, the UGV's arc length and speed
//! with white noise, and a wind estimate that is a low-pass of the true
//! wind at the UAV plus a bias.

use super::truth::Truth;
use rdv_core::model::{principal_angle, Model, UavState, UgvState, NX};
use rdv_core::wind::Wind;

/// The noise of the measurements and of the wind estimate (defaults: an
/// RTK-grade relative navigation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorNoise {
    /// Standard deviation of each position component \[m\].
    pub position: f64,
    /// Standard deviation of each velocity component \[m/s\].
    pub velocity: f64,
    /// Standard deviation of the roll \[rad\].
    pub roll: f64,
    /// Standard deviation of the UGV's arc length \[m\].
    pub ugv_arc: f64,
    /// Standard deviation of the UGV's speed \[m/s\].
    pub ugv_speed: f64,
    /// The wind estimate's low-pass time constant \[s\].
    pub wind_time: f64,
    /// The wind estimate's bias, north, east, down \[m/s\].
    pub wind_bias: [f64; 3],
}

impl Default for SensorNoise {
    fn default() -> Self {
        Self {
            position: 0.02,
            velocity: 0.05,
            roll: 0.2 * core::f64::consts::PI / 180.0,
            ugv_arc: 0.02,
            ugv_speed: 0.05,
            wind_time: 5.0,
            wind_bias: [0.0; 3],
        }
    }
}

impl SensorNoise {
    /// No noise and an exact, immediate wind estimate.
    pub fn exact() -> Self {
        Self {
            position: 0.0,
            velocity: 0.0,
            roll: 0.0,
            ugv_arc: 0.0,
            ugv_speed: 0.0,
            wind_time: 0.0,
            wind_bias: [0.0; 3],
        }
    }
}

/// One step's unit normal draws: position (3), velocity (3), roll, UGV arc
/// length and speed.
pub type SensorDraws = [f64; 9];

/// The onboard estimate of the state and the wind.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// The error state (model.md §4).
    pub x: [f64; NX],
    /// The wind.
    pub wind: Wind,
}

/// The wind estimator's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimator {
    noise: SensorNoise,
    wind: [f64; 3],
}

impl Estimator {
    /// An estimator whose wind estimate starts at `wind` (the planner's).
    pub fn new(noise: SensorNoise, wind: &Wind) -> Self {
        Self {
            noise,
            wind: [wind.north, wind.east, wind.down],
        }
    }

    /// The estimate of `truth` after a step of `dt` \[s\] in the true wind
    /// `wind`, with the step's unit normal draws.
    pub fn estimate(
        &mut self,
        model: &Model,
        truth: &Truth,
        wind: &Wind,
        dt: f64,
        n: &SensorDraws,
    ) -> Estimate {
        let s = &self.noise;
        let a = truth.uav;
        let (cg, sg) = (libm::cos(a.flight_path), libm::sin(a.flight_path));
        let v = [
            a.speed * libm::cos(a.course) * cg + s.velocity * n[3],
            a.speed * libm::sin(a.course) * cg + s.velocity * n[4],
            -a.speed * sg + s.velocity * n[5],
        ];
        let horizontal = libm::hypot(v[0], v[1]);
        let uav = UavState {
            position: [
                a.position[0] + s.position * n[0],
                a.position[1] + s.position * n[1],
                a.position[2] + s.position * n[2],
            ],
            speed: libm::sqrt(horizontal * horizontal + v[2] * v[2]),
            flight_path: libm::atan2(-v[2], horizontal),
            // the course continues the true one's turns (atan2 wraps)
            course: a.course + principal_angle(libm::atan2(v[1], v[0]) - a.course),
            roll: a.roll + s.roll * n[6],
        };
        let arc = truth.ugv_arc + s.ugv_arc * n[7];
        let ugv = UgvState {
            position: model.path.position(arc),
            speed: truth.ugv_speed + s.ugv_speed * n[8],
            arc_length: arc,
        };
        let true_wind = [wind.north, wind.east, wind.down];
        let k = if s.wind_time > 0.0 {
            1.0 - libm::exp(-dt / s.wind_time)
        } else {
            1.0
        };
        for (e, w) in self.wind.iter_mut().zip(true_wind) {
            *e += k * (w - *e);
        }
        let b = s.wind_bias;
        Estimate {
            x: model.to_error(&uav, &ugv),
            wind: Wind {
                north: self.wind[0] + b[0],
                east: self.wind[1] + b[1],
                down: self.wind[2] + b[2],
            },
        }
    }
}
