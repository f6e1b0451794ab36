//! The wind triangle (SPEC 2): from ground-relative flight (ground speed,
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

/// Air-relative flight quantities (SPEC 2, wind triangle).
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

/// Solves the wind triangle (SPEC 2) for ground speed `v` \[m/s\], course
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
    (sin_chi, cos_chi): (S, S),
    (sin_gamma, cos_gamma): (S, S),
    w: &Wind,
) -> AirData<S> {
    let along = cos_chi * cos_gamma * w.north + sin_chi * cos_gamma * w.east - sin_gamma * w.down;
    let airspeed = (v.sq() - v * along * 2.0 + w.speed_squared()).sqrt();
    let sin_flight_path = (v * sin_gamma + w.down) / airspeed;
    // cos(asin q) = sqrt(1 - q^2): the air-mass flight path is within +-90 degrees
    let cos_flight_path = (-sin_flight_path.sq() + 1.0).sqrt();
    let sin_crab = (sin_chi * -w.north + cos_chi * w.east) / (airspeed * cos_flight_path);
    let crab = sin_crab.asin();
    AirData {
        airspeed,
        flight_path: sin_flight_path.asin(),
        heading: chi - crab,
        crab,
        crab_cos: (-sin_crab.sq() + 1.0).sqrt(),
    }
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
