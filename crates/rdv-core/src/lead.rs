//! The desired UAV lead (an rdv option, docs/envelope.md): where the UGV's
//! desired speed is a ground speed the UAV cannot fly in the wind (the UGV
//! slowed for an arc in a tailwind, or fast into a headwind), the UAV's
//! desired ground speed is held to what it can fly, and it leads or trails
//! the UGV; once the UGV's speed is flyable again the gap closes with a
//! time constant.
//!
//! The UAV is desired on the road, `lambda` of arc length ahead of the UGV
//! (behind if negative), at the ground speed
//! `v_A = clamp(v_G - lambda / tau, v_lo(s + lambda), v_hi(s + lambda))`,
//! and the lead follows it, `dlambda/dt = v_A - v_G`. `v_lo` and `v_hi`
//! are the ground speeds of level flight along the road's course at the
//! UAV's arc length at the airspeeds `(1 + m) v_min` and `(1 - m) v_max`.
//! The desired errors `e_x`, `e_y`, `e_chi` (model.md §4) are that point's
//! and course's in the UGV's frame ([`crate::desired::desired`]). The
//! lead is held within the envelope `|lambda| <= L(t)` ([`envelope`]):
//! near it `v_A` follows the envelope even if that is not flyable (the
//! plan weaves there), so that the lead is closed at the predicted
//! rendezvous `t_r`.

use crate::path::Path;
use crate::wind::{ground_speed_for_airspeed, Wind};

/// Time constant `tau` \[s\] with which the desired lead closes.
pub const TIME_CONSTANT: f64 = 15.0;

/// Margin `m` inside the airspeed limits of the band \[-\].
pub const AIRSPEED_MARGIN: f64 = 0.05;

/// Closing speed `c` \[m/s\] of the lead's envelope.
pub const CLOSING_SPEED: f64 = 2.0;

/// Largest lead `L_max` \[m\] either way: a UGV slower than the UAV can
/// fly for longer is followed by weaving, not by flying far ahead.
pub const LEAD_MAX: f64 = 100.0;

/// Time constant `tau_e` \[s\] with which the lead is held to its envelope.
pub const ENVELOPE_TIME: f64 = 0.5;

/// The lead's envelope `L(t) = clamp(c (t_r - tau_e - t), 0, L_max)` \[m\]
/// at `remaining = t_r - t` \[s\] before the predicted rendezvous: held to
/// it with the time constant `tau_e`, the lead lags it by about `c tau_e`
/// and so reaches zero near `t_r`.
pub fn envelope(remaining: f64) -> f64 {
    let l = CLOSING_SPEED * (remaining - ENVELOPE_TIME);
    // (NaN: none)
    if l > 0.0 {
        l.min(LEAD_MAX)
    } else {
        0.0
    }
}

/// The ground speeds the UAV can fly along the UGV's road (see the
/// module's documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UavSpeedBand {
    path: Path,
    wind: Wind,
    /// Airspeeds `(1 + m) v_min`, `(1 - m) v_max` \[m/s\].
    airspeed: [f64; 2],
}

impl UavSpeedBand {
    /// The band along `path` in the wind `wind` for the airspeed limits
    /// `airspeed_min`, `airspeed_max` \[m/s\].
    pub fn new(path: &Path, wind: &Wind, airspeed_min: f64, airspeed_max: f64) -> Self {
        Self {
            path: *path,
            wind: *wind,
            airspeed: [
                (1.0 + AIRSPEED_MARGIN) * airspeed_min,
                (1.0 - AIRSPEED_MARGIN) * airspeed_max,
            ],
        }
    }

    /// The slowest and fastest ground speeds \[m/s\] of level flight along
    /// the road's course at arc length `s` \[m\]: 0 where the crosswind
    /// alone exceeds the lower airspeed, infinite where it exceeds the
    /// upper one (nothing then bounds the speed).
    pub fn ground_speeds(&self, s: f64) -> [f64; 2] {
        let chi = self.path.heading_at(s);
        let root = |va| ground_speed_for_airspeed(va, chi, &self.wind);
        let lo = root(self.airspeed[0]).unwrap_or(0.0);
        let hi = root(self.airspeed[1]).unwrap_or(f64::INFINITY);
        [if lo > 0.0 { lo } else { 0.0 }, hi]
    }

    /// The UAV's desired ground speed `v_A` \[m/s\] where the UGV drives at
    /// `v_g` \[m/s\] at arc length `s` \[m\] with the UAV `lead` \[m\] ahead,
    /// `remaining` \[s\] before the predicted rendezvous.
    pub fn uav_speed(&self, v_g: f64, lead: f64, s: f64, remaining: f64) -> f64 {
        // the UAV flies the road's course where it is, `lead` ahead
        let [lo, hi] = self.ground_speeds(s + lead);
        let v = v_g - lead / TIME_CONSTANT;
        // no band (a NaN bound, or limits closer than the margins): none
        let v_a = if lo.is_nan() || hi.is_nan() || lo > hi {
            v_g
        } else if v < lo {
            lo
        } else if v > hi {
            hi
        } else {
            v
        };
        // held to the envelope: continuous in the lead, and where the
        // envelope is zero (after the rendezvous) `dlambda/dt = -lambda / tau_e`
        let l = envelope(remaining);
        let (down, up) = ((-l - lead) / ENVELOPE_TIME, (l - lead) / ENVELOPE_TIME);
        let rate = v_a - v_g;
        v_g + if rate > up {
            up
        } else if rate < down {
            down
        } else {
            rate
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// A straight road north in a 5 m/s tailwind, airspeeds 10 to 25 m/s.
    fn tailwind_band() -> UavSpeedBand {
        let wind = Wind {
            north: 5.0,
            east: 0.0,
            down: 0.0,
        };
        UavSpeedBand::new(&Path::line([0.0, 0.0], 0.0), &wind, 10.0, 25.0)
    }

    /// In a 5 m/s tailwind along a straight road the band is the airspeed
    /// band shifted by the wind; the UAV's speed is the UGV's less the
    /// lead's closing rate, held inside it.
    #[test]
    fn the_band_is_the_airspeeds_shifted_by_the_wind() {
        let (path, band) = (Path::line([0.0, 0.0], 0.0), tailwind_band());
        let [lo, hi] = band.ground_speeds(100.0);
        assert!((lo - (10.5 + 5.0)).abs() < 1e-12 && (hi - (23.75 + 5.0)).abs() < 1e-12);
        assert_eq!(band.uav_speed(12.0, 0.0, 100.0, 1e9), lo);
        assert_eq!(band.uav_speed(30.0, 0.0, 100.0, 1e9), hi);
        assert!((band.uav_speed(20.0, 30.0, 100.0, 1e9) - 18.0).abs() < 1e-12);
        // a crosswind beyond the upper airspeed leaves no band: the UGV's speed
        let gale = Wind {
            north: 0.0,
            east: 30.0,
            down: 0.0,
        };
        let none = UavSpeedBand::new(&path, &gale, 10.0, 25.0);
        assert_eq!(none.ground_speeds(0.0), [0.0, f64::INFINITY]);
    }

    /// Near the envelope the lead is held to it with `tau_e`; after the
    /// rendezvous it decays with `tau_e`, whatever the band asks.
    #[test]
    fn the_envelope_closes_the_lead_by_the_rendezvous() {
        let band = tailwind_band();
        // the UGV at 12 m/s, slower than the UAV's 15.5: the band asks the lead grow
        let near = 10.0 + ENVELOPE_TIME; // L = c (t_r - tau_e - t) = 20 m
        let l = envelope(near);
        assert!((l - 10.0 * CLOSING_SPEED).abs() < 1e-12, "{l}");
        assert_eq!(band.uav_speed(12.0, 0.0, 0.0, near), 15.5);
        // 1 m inside the envelope and 1 m outside: held with tau_e
        let inside = band.uav_speed(12.0, l - 1.0, 0.0, near);
        assert!(
            (inside - (12.0 + 1.0 / ENVELOPE_TIME)).abs() < 1e-12,
            "{inside}"
        );
        let outside = band.uav_speed(12.0, l + 1.0, 0.0, near);
        assert!((outside - (12.0 - 1.0 / ENVELOPE_TIME)).abs() < 1e-12);
        assert_eq!(envelope(1e4), LEAD_MAX);
        assert_eq!(band.uav_speed(12.0, LEAD_MAX, 0.0, 1e4), 12.0);
        // after the rendezvous: -lambda / tau_e either way
        for lead in [3.0, -3.0] {
            let v = band.uav_speed(12.0, lead, 0.0, -1.0);
            assert!((v - (12.0 - lead / ENVELOPE_TIME)).abs() < 1e-12);
        }
        // trailing, the UGV too fast for the UAV: held from below
        let v = band.uav_speed(40.0, -l - 1.0, 0.0, near);
        assert!((v - (40.0 + 1.0 / ENVELOPE_TIME)).abs() < 1e-12, "{v}");
        assert_eq!(envelope(f64::NAN), 0.0);
    }
}
