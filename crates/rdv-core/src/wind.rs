//! The wind triangle (model.md §2): from ground-relative flight (ground speed,
//! course, flight path angle) and a constant inertial wind to air-relative
//! flight (airspeed, air-mass flight path angle, heading).
//!
//! Frame: North-East-Down. Ground velocity = air velocity + wind.

use crate::ad::{Kernel, Scalar};

/// Constant wind velocity in the inertial NED frame \[m/s\].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wind {
    /// North component `w_x` \[m/s\].
    pub north: f64,
    /// East component `w_y` \[m/s\].
    pub east: f64,
    /// Down component `w_z` \[m/s\].
    pub down: f64,
}

impl Wind {
    /// Wind speed `v_w = |w|` \[m/s\].
    pub fn speed(&self) -> f64 {
        libm::sqrt(self.speed_squared())
    }

    /// `v_w^2 = |w|^2` \[m^2/s^2\].
    pub fn speed_squared(&self) -> f64 {
        self.north * self.north + self.east * self.east + self.down * self.down
    }
}

/// Air-relative flight quantities (model.md §2, wind triangle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AirData<S> {
    /// Airspeed `v_a` \[m/s\].
    pub airspeed: S,
    /// Air-mass-relative flight path angle `gamma_a` \[rad\].
    pub flight_path: S,
    /// Heading `psi_A` \[rad\], the direction the nose points.
    pub heading: S,
    /// Crab angle `chi_A - psi_A` \[rad\].
    pub crab: S,
    /// Cosine of the crab angle \[-\] (from its sine: the crab angle is
    /// within +-90 degrees).
    pub crab_cos: S,
}

/// Solves the wind triangle (model.md §2) for ground speed `v` \[m/s\], course
/// `chi` \[rad\] and flight path angle `gamma` \[rad\] in wind `w`.
pub fn air_data<S: Scalar>(v: S, chi: S, gamma: S, w: &Wind) -> AirData<S> {
    let [airspeed, flight_path, crab, crab_cos] = S::through(&WindTriangle(w), [v, chi, gamma]);
    AirData {
        airspeed,
        flight_path,
        heading: chi - crab,
        crab,
        crab_cos,
    }
}

/// [`air_data`] from the course `chi` with its sine and cosine and the
/// sine and cosine of the flight path angle, for a caller that needs
/// them too (each evaluated once).
pub fn air_data_trig<S: Scalar>(
    v: S,
    chi: S,
    trig_chi: (S, S),
    trig_gamma: (S, S),
    w: &Wind,
) -> AirData<S> {
    let (airspeed, sin_flight_path, sin_crab) = triangle_sines(v, trig_chi, trig_gamma, w);
    let crab = sin_crab.asin();
    AirData {
        airspeed,
        flight_path: sin_flight_path.asin(),
        heading: chi - crab,
        crab,
        crab_cos: cos_of_sine(sin_crab),
    }
}

/// The airspeed \[m/s\] and the crab angle's cosine \[-\] of [`air_data_trig`]
/// alone, without the angles' arcsines (the point-mass rates need no more).
pub fn airspeed_and_crab_cos<S: Scalar>(
    v: S,
    trig_chi: (S, S),
    trig_gamma: (S, S),
    w: &Wind,
) -> (S, S) {
    let (airspeed, _, sin_crab) = triangle_sines(v, trig_chi, trig_gamma, w);
    (airspeed, cos_of_sine(sin_crab))
}

/// The wind triangle's airspeed and the sines of the air-mass flight path
/// and crab angles.
fn triangle_sines<S: Scalar>(
    v: S,
    (sin_chi, cos_chi): (S, S),
    (sin_gamma, cos_gamma): (S, S),
    w: &Wind,
) -> (S, S, S) {
    let along = cos_chi * cos_gamma * w.north + sin_chi * cos_gamma * w.east - sin_gamma * w.down;
    let airspeed = (v.sq() - v * along * 2.0 + w.speed_squared()).sqrt();
    let sin_flight_path = (v * sin_gamma + w.down) / airspeed;
    let sin_crab =
        (sin_chi * -w.north + cos_chi * w.east) / (airspeed * cos_of_sine(sin_flight_path));
    (airspeed, sin_flight_path, sin_crab)
}

/// `cos(asin q) = sqrt(1 - q^2)`: the air-mass flight path and the crab
/// angle are within +-90 degrees.
fn cos_of_sine<S: Scalar>(q: S) -> S {
    (-q.sq() + 1.0).sqrt()
}

/// The wind triangle as a [`Kernel`] of `(v, chi, gamma)`: airspeed,
/// air-mass flight path angle, crab angle and its cosine.
struct WindTriangle<'a>(&'a Wind);

impl Kernel<3, 4> for WindTriangle<'_> {
    fn eval<S: Scalar>(&self, [v, chi, gamma]: [S; 3]) -> [S; 4] {
        let air = air_data_trig(v, chi, chi.sin_cos(), gamma.sin_cos(), self.0);
        [air.airspeed, air.flight_path, air.crab, air.crab_cos]
    }
}

/// Ground velocity (NED, m/s) from air-relative flight and wind: the inverse
/// of [`air_data`], `v_ground = v_a (cos psi cos gamma_a, sin psi cos gamma_a,
/// -sin gamma_a) + w`.
pub fn ground_velocity(airspeed: f64, heading: f64, flight_path: f64, w: &Wind) -> [f64; 3] {
    let cg = libm::cos(flight_path);
    [
        airspeed * libm::cos(heading) * cg + w.north,
        airspeed * libm::sin(heading) * cg + w.east,
        -airspeed * libm::sin(flight_path) + w.down,
    ]
}

/// The ground speed \[m/s\] of level flight along course `course` \[rad\]
/// whose airspeed in the horizontal wind of `w` is `airspeed`: the forward
/// root of `|v e - w| = v_a`, `v = w.e + sqrt((w.e)^2 - |w|^2 + v_a^2)`
/// (the nose forwards; the other root has the air velocity against the
/// ground velocity). `None` when the crosswind exceeds `airspeed`.
pub fn ground_speed_for_airspeed(airspeed: f64, course: f64, w: &Wind) -> Option<f64> {
    let along = w.north * libm::cos(course) + w.east * libm::sin(course);
    let cross2 = w.north * w.north + w.east * w.east - along * along;
    let d = airspeed * airspeed - cross2;
    (d >= 0.0).then(|| along + libm::sqrt(d))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The point-mass rates' shortcut gives the wind triangle's airspeed and
    /// crab cosine to the bit (the cosine of the crab angle itself to
    /// round-off), over courses all round and climbs and dives.
    #[test]
    fn airspeed_and_crab_cos_are_the_triangles() {
        let w = Wind {
            north: -4.33,
            east: 2.5,
            down: 0.7,
        };
        for i in 0..36 {
            for gamma in [-0.3, 0.0, 0.2] {
                let (v, chi) = (18.0, f64::from(i) * 0.1745);
                let trig = (libm::sin(chi), libm::cos(chi));
                let trig_g = (libm::sin(gamma), libm::cos(gamma));
                let air = air_data_trig(v, chi, trig, trig_g, &w);
                let (airspeed, crab_cos) = airspeed_and_crab_cos(v, trig, trig_g, &w);
                assert_eq!((airspeed, crab_cos), (air.airspeed, air.crab_cos));
                assert!((crab_cos - libm::cos(air.crab)).abs() < 1e-14);
            }
        }
    }
}
