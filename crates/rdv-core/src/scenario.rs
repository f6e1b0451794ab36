//! A scenario: the complete, plain-data description of one rendezvous
//! problem (model.md §9) before an aggressiveness index is chosen; and the
//! paper's two scenarios as presets.

use crate::desired::{Descent, DescentSpec};
use crate::lead::UavSpeedBand;
use crate::model::{Model, UavState, UgvState, NU, NX};
use crate::params::{Limits, Uav};
use crate::path::{Path, PathError, Segment};
use crate::road_speed::RoadSpeedLimit;
use crate::wind::Wind;

/// Cost weights of the optimal control problem (model.md §6) and of the
/// projection operator's regulator (solver.md), as diagonals in model.md §4 order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights {
    /// State weight `Q`.
    pub q: [f64; NX],
    /// Input weight `R`.
    pub r: [f64; NU],
    /// Terminal weight `P1`.
    pub p1: [f64; NX],
    /// Regulator state weight `Q_r`.
    pub q_reg: [f64; NX],
    /// Regulator input weight `R_r`.
    pub r_reg: [f64; NU],
    /// Regulator terminal weight `P_r`.
    pub p_reg: [f64; NX],
}

impl Default for Weights {
    /// model.md §6 defaults; the regulator uses the cost's weights.
    fn default() -> Self {
        let q = [0.01, 0.01, 1.0, 1.0, 10.0, 10.0, 10.0, 0.1, 1e-4];
        let r = [1.0, 10.0, 300.0, 1.0];
        let p1 = q.map(|v| 10.0 * v);
        Self {
            q,
            r,
            p1,
            q_reg: q,
            r_reg: r,
            p_reg: p1,
        }
    }
}

/// How the horizon `T` is chosen (model.md §7).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Horizon {
    /// `T = t_m + T_r,d + t_tail` with this `t_tail` \[s\].
    Tail(f64),
    /// A fixed `T` \[s\].
    Fixed(f64),
}

/// Which desired speed the desired curve follows (model.md §7, docs/envelope.md).
/// With the feature `serde` it is read and written by [`DesiredSpeed::name`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum DesiredSpeed {
    /// model.md §7's closed form: `v0`, then decelerating to `v_f` over the
    /// descent, whatever the road.
    #[default]
    Descent,
    /// The same, but never above the road's speed limit
    /// ([`RoadSpeedLimit`]): slower on arcs so that the desired UGV stays
    /// inside its friction circle; the desired arc length and descent follow
    /// the slower speed (integrated, no longer closed form).
    RoadLimited,
    /// [`DesiredSpeed::RoadLimited`] for the UGV, and the UAV's desired
    /// ground speed held to the airspeeds it can fly along the road
    /// ([`UavSpeedBand`]): it leads or trails the UGV where the UGV's speed
    /// is not flyable, and closes the gap after ([`crate::lead`]).
    VehicleLimited,
}

impl DesiredSpeed {
    /// Every desired speed, in a fixed order.
    pub const ALL: [DesiredSpeed; 3] = [
        DesiredSpeed::Descent,
        DesiredSpeed::RoadLimited,
        DesiredSpeed::VehicleLimited,
    ];

    /// Its name in scenario files and Python.
    pub fn name(self) -> &'static str {
        match self {
            DesiredSpeed::Descent => "descent",
            DesiredSpeed::RoadLimited => "road_limited",
            DesiredSpeed::VehicleLimited => "vehicle_limited",
        }
    }

    /// The desired speed called `name`, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|d| d.name() == name)
    }
}

/// A rendezvous scenario (model.md §9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scenario {
    /// UAV parameters.
    pub uav: Uav,
    /// Limits of both vehicles.
    pub limits: Limits,
    /// Wind (NED) \[m/s\].
    pub wind: Wind,
    /// UGV path (its origin and heading are the UGV's start).
    pub path: Path,
    /// Initial UAV state (inertial, NED).
    pub uav0: UavState,
    /// Initial UGV speed \[m/s\] (it starts at arc length 0).
    pub ugv_speed0: f64,
    /// Manoeuvre start `t_m` \[s\].
    pub t_m: f64,
    /// Longest descent distance `s_f` \[m\].
    pub s_f: f64,
    /// Cruise speed `v0` \[m/s\].
    pub v0: f64,
    /// Touch-down speed `v_f` \[m/s\].
    pub v_f: f64,
    /// Airspeed whose zero-thrust glide is the steepest desired descent
    /// `gamma_1` (`k_aggr = 1`) \[m/s\]: model.md §7 takes `v_max`; the
    /// approach airspeed gives a descent the model flies straight at the
    /// desired curve's speeds (docs/envelope.md).
    pub glide_airspeed: f64,
    /// The desired speed's rule (default model.md §7's).
    pub desired_speed: DesiredSpeed,
    /// Time step `dt` \[s\].
    pub dt: f64,
    /// Horizon rule.
    pub horizon: Horizon,
    /// Cost and regulator weights.
    pub weights: Weights,
}

impl Scenario {
    /// The dynamics model of this scenario.
    pub fn model(&self) -> Model {
        Model {
            uav: self.uav,
            wind: self.wind,
            path: self.path,
        }
    }

    /// Initial UGV state.
    pub fn ugv0(&self) -> UgvState {
        UgvState {
            position: self.path.origin,
            speed: self.ugv_speed0,
            arc_length: 0.0,
        }
    }

    /// The descent for aggressiveness index `k_aggr` (model.md §7).
    pub fn descent(&self, k_aggr: f64) -> Descent {
        Descent::new(
            &self.uav,
            DescentSpec {
                k_aggr,
                z0: self.uav0.position[2],
                s_f: self.s_f,
                v0: self.v0,
                v_f: self.v_f,
                t_m: self.t_m,
                glide_airspeed: self.glide_airspeed,
                speed_limit: match self.desired_speed {
                    DesiredSpeed::Descent => None,
                    DesiredSpeed::RoadLimited | DesiredSpeed::VehicleLimited => {
                        Some(RoadSpeedLimit::new(&self.path, self.limits.ugv_accel_max))
                    }
                },
                uav_band: (self.desired_speed == DesiredSpeed::VehicleLimited).then(|| {
                    let l = &self.limits;
                    UavSpeedBand::new(&self.path, &self.wind, l.airspeed_min, l.airspeed_max)
                }),
            },
        )
    }

    /// The horizon `T` \[s\] for `k_aggr` (model.md §7).
    pub fn horizon_time(&self, k_aggr: f64) -> f64 {
        self.horizon_time_for(&self.descent(k_aggr))
    }

    /// The horizon `T` \[s\] for the descent `descent` of this scenario
    /// (an integrated descent is built once, then asked).
    pub fn horizon_time_for(&self, descent: &Descent) -> f64 {
        match self.horizon {
            Horizon::Fixed(t) => t,
            Horizon::Tail(tail) => self.t_m + descent.rendezvous_time + tail,
        }
    }

    /// Number of steps `N = ceil(T / dt)` (model.md §7); 0 if not finite.
    pub fn steps(&self, k_aggr: f64) -> usize {
        self.steps_for(&self.descent(k_aggr))
    }

    /// Number of steps `N` for the descent `descent` of this scenario.
    pub fn steps_for(&self, descent: &Descent) -> usize {
        let n = self.step_count(descent);
        if (0.0..1e9).contains(&n) {
            n as usize
        } else {
            0
        }
    }

    /// `N = ceil(T / dt)` for the descent `descent`, as a number before
    /// any range check (validation bounds it; non-finite if `T` or `dt` is).
    pub fn step_count(&self, descent: &Descent) -> f64 {
        libm::ceil(self.horizon_time_for(descent) / self.dt - 1e-9)
    }

    /// The paper's straight-line scenario (model.md §9).
    pub fn straight() -> Self {
        let heading = core::f64::consts::FRAC_PI_4;
        // 5 km: longer than the UGV drives within any k_aggr's horizon.
        let path = Path::new(
            &[Segment::Straight { length: 5000.0 }],
            [0.0, 0.0],
            heading,
            10.0,
        );
        Self::paper(path, heading)
    }

    /// The paper's 90-degree-turn scenario (model.md §9): 1200 m straight north,
    /// a right turn of radius 35 m, 1200 m straight east.
    pub fn turn90() -> Self {
        let path = Path::new(
            &[
                Segment::Straight { length: 1200.0 },
                Segment::Arc {
                    radius: 35.0,
                    angle: core::f64::consts::FRAC_PI_2,
                },
                Segment::Straight { length: 1200.0 },
            ],
            [0.0, 0.0],
            0.0,
            10.0,
        );
        Self::paper(path, 0.0)
    }

    fn paper(path: Result<Path, PathError>, course: f64) -> Self {
        let limits = Limits::default();
        // The presets' paths are valid by construction; fall back to a
        // straight path rather than panic.
        let path = path.unwrap_or_else(|_| Path::line([0.0, 0.0], course));
        Self {
            uav: Uav::default(),
            limits,
            wind: Wind {
                north: -4.33,
                east: 2.5,
                down: 0.0,
            },
            path,
            uav0: UavState {
                position: [0.0, 0.0, -50.0],
                speed: 18.0,
                flight_path: 0.0,
                course,
                roll: 0.0,
            },
            ugv_speed0: 18.0,
            t_m: 50.0,
            s_f: 2000.0,
            v0: 18.0,
            // 1.15 v_min (model.md §9) written out: the product rounds to
            // 13.799999999999999, one ulp from the scenario files' 13.8
            v_f: 13.8,
            glide_airspeed: limits.airspeed_max,
            desired_speed: DesiredSpeed::Descent,
            dt: 0.1,
            horizon: Horizon::Tail(20.0),
            weights: Weights::default(),
        }
    }
}
