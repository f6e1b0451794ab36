//! How the onboard loop runs ([`LoopSettings`]): rates, replanning, the
//! touchdown tolerances, the safety monitor and the go-around. Fields are
//! named in errors as in the scenario files' `[onboard]` and `[touchdown]`.

use crate::validate::{check, positive, InputError};

/// How the loop replans (solver.md §8).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Replanning {
    /// Never: the first plan is flown with the regulator's feedback alone.
    Off,
    /// A fixed number of Newton steps from the shifted plan, at the last
    /// barrier stage (at the second if its projection violates a state
    /// bound; [`crate::pronto::solve_real_time`]).
    RealTime {
        /// Newton steps per replan (at least 1).
        iterations: usize,
    },
    /// A warm-started solve to the solver's tolerance.
    Full,
}

/// What counts as a landing (model.md §10): the errors at touchdown, the
/// first instant after `t_m` with `e_z >= -0.1 m`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Touchdown {
    /// Largest `|e_x|` \[m\].
    pub e_x: f64,
    /// Largest `|e_y|` \[m\].
    pub e_y: f64,
    /// Largest `|e_v|` \[m/s\].
    pub e_v: f64,
    /// Largest `|e_chi|` \[rad\].
    pub e_chi: f64,
    /// Largest sink rate `-dz/dt` \[m/s\].
    pub sink_rate: f64,
}

impl Default for Touchdown {
    fn default() -> Self {
        Self {
            e_x: 0.5,
            e_y: 0.5,
            e_v: 0.5,
            e_chi: 2.0 * core::f64::consts::PI / 180.0,
            sink_rate: 1.0,
        }
    }
}

/// The climb-out of a go-around (solver.md §8): wings level, a climb at
/// `climb_angle` until `safe_height`, the airspeed held at
/// `airspeed`, the UGV holding its speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoAround {
    /// Height to climb to \[m\] above the ground.
    pub safe_height: f64,
    /// Flight path angle of the climb \[rad\].
    pub climb_angle: f64,
    /// Airspeed to hold \[m/s\].
    pub airspeed: f64,
    /// Roll feedback \[1/s\]: roll rate per radian of roll.
    pub roll_gain: f64,
    /// Flight path feedback \[1/s\]: normal acceleration per radian of
    /// flight path error, over the speed.
    pub flight_path_gain: f64,
    /// Airspeed feedback \[1/s\]: acceleration per m/s of airspeed error.
    pub airspeed_gain: f64,
    /// Largest load factor of the climb-out \[-\]: an abort may pull more
    /// than the plan's `load_factor_max` (a comfort and smoothness bound),
    /// up to the lift coefficient's limit.
    pub load_factor_max: f64,
}

impl Default for GoAround {
    fn default() -> Self {
        Self {
            safe_height: 30.0,
            climb_angle: 6.0 * core::f64::consts::PI / 180.0,
            airspeed: 16.0,
            roll_gain: 1.0,
            flight_path_gain: 1.0,
            airspeed_gain: 0.5,
            load_factor_max: 1.5,
        }
    }
}

/// Newton steps of a real-time replan by default, at most (a replan whose
/// decrement meets the tolerance ends early): one step from a plan the
/// turbulence has pushed away leaves it too far from its optimum too often
/// (docs/campaign-history.md, "Replan steps"), and three too often after
/// the UGV's turn on turn90, where the plan changes most
/// (docs/campaign.md, "Eight replan steps").
pub const REAL_TIME_STEPS: usize = 8;

/// The onboard loop's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopSettings {
    /// Rate of the tracking commands \[Hz\] (zero-order hold between them).
    pub control_rate: f64,
    /// How the loop replans.
    pub replanning: Replanning,
    /// Time between replans \[s\]: a whole number of the grid's steps.
    pub replan_period: f64,
    /// Wall-clock deadline of a replan \[s\], through the environment's
    /// clock (infinite: none). A replan that misses it leaves the previous
    /// plan in force.
    pub deadline: f64,
    /// Height \[m\] below which a predicted miss aborts the landing.
    pub decision_height: f64,
    /// Height \[m\] below which the landing is committed: no abort (a
    /// climb-out from lower touches the ground anyway) and no replan, the
    /// plan in force flown to touchdown by the tracking (a replan starts
    /// from the measured state, so in the last seconds it keeps a gust's
    /// sink where the tracking would correct it; docs/campaign.md).
    pub commit_height: f64,
    /// Consecutive failed replans that abort the landing.
    pub max_failed_replans: usize,
    /// A real-time replan whose Newton decrement is above this fraction of
    /// its merit is too far from its optimum for its step to be trusted:
    /// it fails, and the plan in force stays.
    pub max_relative_decrement: f64,
    /// The touchdown tolerances the monitor predicts against.
    pub touchdown: Touchdown,
    /// The climb-out of a go-around.
    pub go_around: GoAround,
}

impl Default for LoopSettings {
    fn default() -> Self {
        Self {
            control_rate: 50.0,
            replanning: Replanning::RealTime {
                iterations: REAL_TIME_STEPS,
            },
            replan_period: 1.0,
            deadline: f64::INFINITY,
            decision_height: 5.0,
            commit_height: 2.0,
            max_failed_replans: 3,
            max_relative_decrement: 10.0,
            touchdown: Touchdown::default(),
            go_around: GoAround::default(),
        }
    }
}

impl LoopSettings {
    /// Checks every setting's range for a grid of step `dt` \[s\]; the error
    /// names the field as in the scenario files' `[onboard]` and
    /// `[touchdown]` sections.
    pub fn validate(&self, dt: f64) -> Result<(), InputError> {
        let rate = self.control_rate;
        check(
            "onboard.control_rate_hz",
            rate,
            rate > 0.0 && rate <= 1000.0,
            "0 < rate <= 1000 Hz",
        )?;
        if let Replanning::RealTime { iterations } = self.replanning {
            let n = iterations as f64;
            check("onboard.replan_steps", n, iterations >= 1, "at least 1")?;
        }
        let p = self.replan_period;
        let steps = p / dt;
        let whole = libm::fabs(steps - libm::round(steps)) < 1e-9 * steps.max(1.0) && steps >= 1.0;
        check(
            "onboard.replan_period_s",
            p,
            whole,
            "a whole number (>= 1) of the grid's steps dt",
        )?;
        if self.deadline.is_nan() || self.deadline <= 0.0 {
            return Err(InputError {
                field: "onboard.replan_deadline_s",
                index: None,
                value: self.deadline,
                allowed: "a number > 0 (infinite: none)",
            });
        }
        positive(
            "onboard.max_relative_decrement",
            self.max_relative_decrement,
        )?;
        positive("onboard.decision_height_m", self.decision_height)?;
        let c = self.commit_height;
        let allowed = "0 <= commit_height < decision_height";
        check(
            "onboard.commit_height_m",
            c,
            c >= 0.0 && c < self.decision_height,
            allowed,
        )?;
        let t = &self.touchdown;
        positive("touchdown.e_x_m", t.e_x)?;
        positive("touchdown.e_y_m", t.e_y)?;
        positive("touchdown.e_v_m_s", t.e_v)?;
        positive("touchdown.e_chi_deg", t.e_chi)?;
        positive("touchdown.sink_rate_m_s", t.sink_rate)?;
        let g = &self.go_around;
        positive("onboard.safe_height_m", g.safe_height)?;
        let c = g.climb_angle;
        check(
            "onboard.climb_angle_deg",
            c,
            c > 0.0 && c < 0.5,
            "0 < climb_angle < 28 deg",
        )?;
        positive("onboard.go_around_airspeed_m_s", g.airspeed)?;
        positive("onboard.roll_gain", g.roll_gain)?;
        positive("onboard.flight_path_gain", g.flight_path_gain)?;
        positive("onboard.airspeed_gain", g.airspeed_gain)?;
        let n = g.load_factor_max;
        check(
            "onboard.go_around_load_factor_max",
            n,
            (1.0..=4.0).contains(&n),
            "1 <= load factor <= 4",
        )
    }

    /// The replan period in steps of `dt` \[s\].
    pub fn replan_steps(&self, dt: f64) -> usize {
        let steps = libm::round(self.replan_period / dt);
        if steps >= 1.0 && steps.is_finite() {
            steps as usize
        } else {
            1
        }
    }
}
