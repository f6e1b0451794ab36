//! The road's speed limit (an rdv option, docs/envelope.md): the fastest
//! the UGV's desired speed may be at each arc length so that the desired
//! curve stays inside the friction circle of model.md §3.
//!
//! On an arc of curvature `kappa` the limit is `sqrt(f_lat a_max / kappa)`,
//! the speed whose lateral acceleration is the fraction `f_lat` of the
//! friction circle's radius `a_max`; it leaves `sqrt(1 - f_lat^2) a_max`
//! for the longitudinal acceleration. Before an arc the limit rises as a
//! braking at `f_brake a_max` would, `sqrt(v_arc^2 + 2 f_brake a_max d)` at
//! a distance `d` before it, and after the arc as the same acceleration
//! would: the limit is continuous, so the desired speed that follows it is
//! too. The arc's extent includes half the curvature transition on either
//! side, where the blended curvature is between the neighbours'.

use crate::path::{Path, MAX_SEGMENTS};

/// Fraction `f_lat` of `a_max` the limited desired speed asks of the
/// lateral acceleration on an arc \[-\].
pub const LATERAL_FRACTION: f64 = 0.8;

/// Fraction `f_brake` of `a_max` the limited desired speed brakes with
/// before an arc and accelerates with after it \[-\].
pub const BRAKING_FRACTION: f64 = 0.5;

/// One arc's limit: its extent \[m\] of arc length and the square of its
/// speed limit \[m^2/s^2\].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct ArcLimit {
    from: f64,
    to: f64,
    speed_sq: f64,
}

/// The road's speed limit along a path (see the module's documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoadSpeedLimit {
    arcs: [ArcLimit; MAX_SEGMENTS],
    count: usize,
    /// `2 f_brake a_max` \[m/s^2\].
    two_brake: f64,
}

impl RoadSpeedLimit {
    /// The limit along `path` for the friction circle's radius `accel_max`
    /// \[m/s^2\]. A path without arcs, or a radius that is not a positive
    /// number, limits nothing.
    pub fn new(path: &Path, accel_max: f64) -> Self {
        let mut limit = Self {
            arcs: [ArcLimit::default(); MAX_SEGMENTS],
            count: 0,
            two_brake: 2.0 * BRAKING_FRACTION * accel_max,
        };
        if !(accel_max > 0.0 && accel_max.is_finite()) {
            return limit;
        }
        let half = 0.5 * path.transition;
        let segments = path.segments();
        let mut start = 0.0;
        for (i, seg) in segments.iter().enumerate() {
            let (length, kappa) = (seg.length(), libm::fabs(seg.curvature()));
            // the last segment continues beyond the path's end
            let end = if i + 1 == segments.len() {
                f64::INFINITY
            } else {
                start + length + half
            };
            if kappa > 0.0 {
                if let Some(slot) = limit.arcs.get_mut(limit.count) {
                    *slot = ArcLimit {
                        from: start - half,
                        to: end,
                        speed_sq: LATERAL_FRACTION * accel_max / kappa,
                    };
                    limit.count += 1;
                }
            }
            start += length;
        }
        limit
    }

    /// Whether any arc limits the speed.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The speed limit \[m/s\] at arc length `s` \[m\] (infinite where no
    /// arc limits it).
    pub fn speed(&self, s: f64) -> f64 {
        let mut least = f64::INFINITY;
        for arc in self.arcs.iter().take(self.count) {
            let d = if s < arc.from {
                arc.from - s
            } else if s > arc.to {
                s - arc.to
            } else {
                0.0
            };
            let v_sq = arc.speed_sq + self.two_brake * d;
            if v_sq < least {
                least = v_sq;
            }
        }
        libm::sqrt(least)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::path::Segment;

    fn road() -> Path {
        let segments = [
            Segment::Straight { length: 200.0 },
            Segment::Arc {
                radius: 50.0,
                angle: -1.0,
            },
            Segment::Straight { length: 300.0 },
        ];
        Path::new(&segments, [0.0, 0.0], 0.0, 10.0).unwrap()
    }

    /// On the arc (and half the transitions) the lateral acceleration at the
    /// limit is `f_lat a_max`; before and after it the limit is the braking
    /// parabola; on a straight road nothing limits.
    #[test]
    fn the_limit_is_the_arcs_friction_speed_and_the_braking_parabola() {
        let a_max = 3.0;
        let lim = RoadSpeedLimit::new(&road(), a_max);
        for s in [195.0, 220.0, 250.0, 255.0] {
            let v = lim.speed(s);
            let lateral = v * v / 50.0;
            assert!(
                (lateral - LATERAL_FRACTION * a_max).abs() < 1e-12,
                "{s}: {lateral}"
            );
        }
        for (s, d) in [(100.0, 95.0), (300.0, 300.0 - 255.0)] {
            let v = lim.speed(s);
            let expected = LATERAL_FRACTION * a_max * 50.0 + 2.0 * BRAKING_FRACTION * a_max * d;
            assert!((v * v - expected).abs() < 1e-9, "{s}: {v}");
        }
        let straight = Path::line([0.0, 0.0], 0.3);
        assert!(RoadSpeedLimit::new(&straight, a_max).is_empty());
        assert_eq!(
            RoadSpeedLimit::new(&straight, a_max).speed(10.0),
            f64::INFINITY
        );
        assert!(RoadSpeedLimit::new(&road(), f64::NAN).is_empty());
    }

    /// A road that ends on an arc keeps the arc's limit beyond its end.
    #[test]
    fn a_final_arc_limits_beyond_the_paths_end() {
        let segments = [
            Segment::Straight { length: 100.0 },
            Segment::Arc {
                radius: 80.0,
                angle: 0.5,
            },
        ];
        let path = Path::new(&segments, [0.0, 0.0], 0.0, 0.0).unwrap();
        let lim = RoadSpeedLimit::new(&path, 2.0);
        let v = lim.speed(1e4);
        assert!((v * v - LATERAL_FRACTION * 2.0 * 80.0).abs() < 1e-9);
    }
}
