//! The true wind of the simulator (model.md §10): the scenario's mean wind
//! with a logarithmic shear near the ground, Dryden turbulence and
//! 1-cosine discrete gusts.

use super::dryden::{Draws, Dryden};
use rdv_core::wind::Wind;

/// MIL-F-8785C's surface roughness for the shear, 0.15 ft \[m\].
pub const ROUGHNESS: f64 = 0.15 * 0.3048;

/// Knots in metres per second.
pub const KNOT: f64 = 0.514444;

/// The mean wind's change with height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shear {
    /// None: the mean wind at every height.
    None,
    /// MIL-F-8785C's log profile `W(h) = W_ref ln(h / z0) / ln(h_ref / z0)`,
    /// `z0 = 0.15 ft`, through the mean wind at `reference_height` \[m\]:
    /// the horizontal mean wind falls to zero at the ground.
    Log {
        /// The height at which the mean wind is the scenario's \[m\].
        reference_height: f64,
    },
}

/// A 1-cosine discrete gust: `V = (V_m / 2)(1 - cos(pi x / d_m))` over the
/// distance `x` flown through the air into it, then `V_m`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gust {
    /// When it starts \[s\].
    pub start: f64,
    /// Its length `d_m` \[m\].
    pub length: f64,
    /// Its amplitude `V_m` per axis, north, east, down \[m/s\].
    pub amplitude: [f64; 3],
}

/// What makes the true wind.
#[derive(Clone, Debug, PartialEq)]
pub struct WindSettings {
    /// The mean wind (the scenario's) \[m/s, NED\].
    pub mean: Wind,
    /// Its shear.
    pub shear: Shear,
    /// The wind speed at 20 ft that sets the turbulence's intensity
    /// \[m/s\] (0: no turbulence).
    pub w20: f64,
    /// Discrete gusts.
    pub gusts: Vec<Gust>,
}

/// The true wind at one instant and its parts \[m/s, NED\].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WindParts {
    /// The mean wind with its shear.
    pub mean: [f64; 3],
    /// The turbulence.
    pub turbulence: [f64; 3],
    /// The gusts.
    pub gust: [f64; 3],
}

impl WindParts {
    /// Their sum: the wind.
    pub fn total(&self) -> Wind {
        let s = |i: usize| self.mean[i] + self.turbulence[i] + self.gust[i];
        Wind {
            north: s(0),
            east: s(1),
            down: s(2),
        }
    }
}

/// The true wind's state: the turbulence filters and how far the UAV has
/// flown into each gust.
#[derive(Clone, Debug)]
pub struct TrueWind {
    settings: WindSettings,
    dryden: Dryden,
    into_gust: Vec<f64>,
}

impl TrueWind {
    /// The wind of `settings`, its turbulence in its stationary state
    /// (`draws`), for an airspeed near `airspeed` \[m/s\] at `height` \[m\].
    pub fn new(settings: WindSettings, draws: &Draws, height: f64, airspeed: f64) -> Self {
        let sc = super::dryden::scales(height, settings.w20);
        let v = airspeed.max(1.0);
        let n = settings.gusts.len();
        Self {
            settings,
            dryden: Dryden::stationary(draws, [sc.l_uv / v, sc.l_w / v]),
            into_gust: vec![0.0; n],
        }
    }

    /// The settings.
    pub fn settings(&self) -> &WindSettings {
        &self.settings
    }

    /// The mean wind with its shear at `height` \[m\].
    pub fn mean_at(&self, height: f64) -> [f64; 3] {
        let m = &self.settings.mean;
        let f = match self.settings.shear {
            Shear::None => 1.0,
            Shear::Log { reference_height } => {
                let h = height.max(ROUGHNESS);
                libm::log(h / ROUGHNESS)
                    / libm::log(reference_height.max(2.0 * ROUGHNESS) / ROUGHNESS)
            }
        };
        [m.north * f, m.east * f, m.down]
    }

    /// Advances the wind by `dt` \[s\] to time `t + dt` \[s\] for a UAV at
    /// `height` \[m\] flying at `airspeed` \[m/s\] on heading `heading`
    /// \[rad\] (the turbulence's axes), with the step's unit normal draws.
    pub fn step(
        &mut self,
        t: f64,
        dt: f64,
        height: f64,
        airspeed: f64,
        heading: f64,
        draws: &Draws,
    ) -> WindParts {
        let w20 = self.settings.w20;
        let turbulence = if w20 > 0.0 {
            let [u, v, w] = self.dryden.step(dt, height, airspeed, w20, draws);
            let (s, c) = (libm::sin(heading), libm::cos(heading));
            [u * c - v * s, u * s + v * c, w]
        } else {
            [0.0; 3]
        };
        let mut gust = [0.0; 3];
        for (g, x) in self.settings.gusts.iter().zip(self.into_gust.iter_mut()) {
            if t + dt > g.start {
                *x += airspeed * dt;
            }
            let f = if *x <= 0.0 {
                0.0
            } else if *x >= g.length {
                1.0
            } else {
                0.5 * (1.0 - libm::cos(core::f64::consts::PI * *x / g.length))
            };
            for (o, a) in gust.iter_mut().zip(g.amplitude) {
                *o += f * a;
            }
        }
        WindParts {
            mean: self.mean_at(height),
            turbulence,
            gust,
        }
    }
}
