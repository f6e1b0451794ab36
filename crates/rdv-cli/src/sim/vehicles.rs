//! Both true vehicles flown by acceleration commands, one step at a time
//! (docs/companion.md, "The emulator"): the truth of [`super::truth`] in
//! the true wind of [`super::wind`] (turbulence, shear, gusts of the
//! scenario's `[simulation]` section), for an autopilot emulator that
//! receives setpoints over MAVLink. Its inner loop turns a commanded
//! inertial acceleration of the UAV into the point-mass model's inputs
//! (model.md §2) by inverting the model without wind: thrust from the
//! tangential part, the lift coefficient and the roll to aim at from the
//! normal part, roll rate by a proportional loop on the roll.

use super::config::SimulationSection;
use super::dryden::Draws;
use super::flight::normals;
use super::truth::{Truth, UgvResponse};
use super::wind::{TrueWind, WindParts};
use crate::error::Error;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use rdv_core::model::{input, lift_drag, Model};
use rdv_core::params::Limits;
use rdv_core::rk4::Input;
use rdv_core::scenario::Scenario;

/// The inner loop's roll gain \[1/s\]: roll rate per radian of roll error.
pub const ROLL_GAIN: f64 = 4.0;

/// Both vehicles, their wind and their clock.
#[derive(Clone, Debug)]
pub struct Vehicles {
    model: Model,
    limits: Limits,
    truth: Truth,
    wind: TrueWind,
    ugv: UgvResponse,
    rng: ChaCha8Rng,
    t: f64,
    step: f64,
    last_wind: WindParts,
}

impl Vehicles {
    /// The vehicles of `scenario` at its initial state in the wind of
    /// `section`, every draw from `seed`.
    pub fn new(scenario: &Scenario, section: &SimulationSection, seed: u64) -> Result<Self, Error> {
        let onboard = super::config::OnboardSection::default();
        let touchdown = super::config::TouchdownSection::default();
        let fs = section.to_flight(scenario, &onboard, &touchdown, 1)?;
        let model = scenario.model();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let uav = scenario.uav0;
        let airspeed = model
            .air_data_at(&model.to_error(&uav, &scenario.ugv0()), &model.wind)
            .airspeed;
        let draws: Draws = normals(&mut rng);
        let wind = TrueWind::new(fs.wind.clone(), &draws, -uav.position[2], airspeed);
        let last_wind = WindParts {
            mean: wind.mean_at(-uav.position[2]),
            turbulence: [0.0; 3],
            gust: [0.0; 3],
        };
        Ok(Self {
            model,
            limits: scenario.limits,
            truth: Truth {
                uav,
                ugv_arc: 0.0,
                ugv_speed: scenario.ugv_speed0,
                ugv_accel: 0.0,
                ugv_disturbance: 0.0,
            },
            wind,
            ugv: UgvResponse {
                noise: 0.0,
                ..fs.ugv
            },
            rng,
            t: 0.0,
            step: fs.step,
            last_wind,
        })
    }

    /// The time \[s\].
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The true state.
    pub fn truth(&self) -> &Truth {
        &self.truth
    }

    /// The model (its path: the UGV's, in the scenario's frame).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The true wind at the UAV over the last step.
    pub fn wind(&self) -> WindParts {
        self.last_wind
    }

    /// The inputs that give the UAV the inertial acceleration `a` \[m/s^2,
    /// NED\] (see the module's text), clamped to the limits; `ugv_accel`
    /// \[m/s^2\] the UGV's command.
    pub fn inputs_for(&self, a: &[f64; 3], ugv_accel: f64) -> Input {
        let s = &self.truth.uav;
        let uav = &self.model.uav;
        let (cg, sg) = (libm::cos(s.flight_path), libm::sin(s.flight_path));
        let (cc, sc) = (libm::cos(s.course), libm::sin(s.course));
        let tangent = [cg * cc, cg * sc, -sg];
        let up = [-sg * cc, -sg * sc, -cg];
        let side = [-sc, cc, 0.0];
        let dot = |u: &[f64; 3]| a[0] * u[0] + a[1] * u[1] + a[2] * u[2];
        let g = uav.gravity;
        let vertical = dot(&up) + g * cg;
        let lateral = dot(&side);
        let lift = uav.mass * libm::hypot(vertical, lateral);
        let roll_wanted =
            libm::atan2(lateral, vertical).clamp(-self.limits.roll_max, self.limits.roll_max);
        let air = self
            .model
            .air_data_at(
                &self
                    .model
                    .to_error(&self.truth.uav, &self.truth.ugv(&self.model)),
                &self.last_wind.total(),
            )
            .airspeed
            .max(1.0);
        let qs = 0.5 * uav.air_density * uav.wing_area * air * air;
        let cl = (lift / qs).clamp(
            -self.limits.lift_coefficient_max,
            self.limits.lift_coefficient_max,
        );
        let (_, drag) = lift_drag(uav, air, cl);
        let thrust =
            (uav.mass * (dot(&tangent) + g * sg) + drag).clamp(0.0, self.limits.thrust_max);
        let rr = self.limits.roll_rate_max;
        let roll_rate = (ROLL_GAIN * (roll_wanted - s.roll)).clamp(-rr, rr);
        let mut u = Input::zeros();
        u[input::THRUST] = thrust;
        u[input::ROLL_RATE] = roll_rate;
        u[input::LIFT] = cl;
        u[input::ACCEL] = ugv_accel.clamp(-self.limits.ugv_accel_max, self.limits.ugv_accel_max);
        u
    }

    /// Advances `duration` \[s\] at the simulation's step with the UAV
    /// commanded to accelerate by `a` \[m/s^2, NED\] and the UGV by
    /// `ugv_accel` \[m/s^2\] (the inner loop runs at every step).
    pub fn advance(&mut self, a: &[f64; 3], ugv_accel: f64, duration: f64) {
        let n = (duration / self.step).round().max(1.0) as usize;
        let h = duration / n as f64;
        for _ in 0..n {
            let u = self.inputs_for(a, ugv_accel);
            let height = -self.truth.uav.position[2];
            let air = self
                .model
                .air_data_at(
                    &self.truth.error_state(&self.model),
                    &self.last_wind.total(),
                )
                .airspeed;
            let draws: Draws = normals(&mut self.rng);
            self.last_wind = self
                .wind
                .step(self.t, h, height, air, self.truth.uav.course, &draws);
            let wind = self.last_wind.total();
            self.truth
                .step(&self.model, &wind, &u, h, &self.ugv, (0.0, 0.0));
            self.t += h;
        }
    }
}
