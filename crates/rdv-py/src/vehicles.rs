//! `rdv._rdv.Vehicles`: both true vehicles stepped by acceleration
//! commands ([`rdv_cli::sim::vehicles::Vehicles`]), for an autopilot
//! emulator (tests/python/mavlink_emulator.py).

use super::{named, to_py};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rdv_cli::scenario_file::ScenarioFile;
use rdv_cli::sim::config::Level;
use rdv_cli::sim::vehicles::Vehicles;
use rdv_cli::sim::SimOverrides;

/// Both vehicles of a scenario in its true wind, in the scenario's NED frame.
#[pyclass(name = "Vehicles")]
pub struct NativeVehicles {
    inner: Vehicles,
}

#[pymethods]
impl NativeVehicles {
    /// The vehicles of scenario text `text` at its initial state, the
    /// wind of its `[simulation]` section (`turbulence` overriding its
    /// level), every draw from `seed`.
    #[new]
    #[pyo3(signature = (text, turbulence=None, seed=1))]
    fn new(text: &str, turbulence: Option<&str>, seed: u64) -> PyResult<Self> {
        let file = ScenarioFile::parse(text, "scenario").map_err(to_py)?;
        let overrides = SimOverrides {
            turbulence: named(
                "turbulence",
                turbulence,
                Level::from_name,
                "none, light, moderate, severe",
            )?,
            ..SimOverrides::default()
        };
        let section = overrides.apply(file.simulation.clone().unwrap_or_default());
        let (core, _) = file.to_core().map_err(to_py)?;
        let inner = Vehicles::new(&core, &section, seed).map_err(to_py)?;
        Ok(Self { inner })
    }

    /// Advances `duration` s with the UAV commanded to accelerate by
    /// `accel` (m/s^2, NED) and the UGV by `ugv_accel` (m/s^2).
    fn advance(&mut self, accel: [f64; 3], ugv_accel: f64, duration: f64) -> PyResult<()> {
        let ok = accel.iter().all(|a| a.is_finite()) && ugv_accel.is_finite();
        if !(ok && duration.is_finite() && duration > 0.0 && duration <= 10.0) {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "advance: accel {accel:?}, ugv_accel {ugv_accel} must be finite and duration {duration} in (0, 10] s"
            )));
        }
        self.inner.advance(&accel, ugv_accel, duration);
        Ok(())
    }

    /// The state: `t` (s); the UAV's `uav_position`, `uav_velocity` (m,
    /// m/s, NED), `roll`, `flight_path`, `course` (rad), `airspeed` (m/s);
    /// the UGV's `ugv_position`, `ugv_velocity`, `ugv_arc` (m); the true
    /// `wind` at the UAV (m/s, NED).
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let v = &self.inner;
        let t = v.truth();
        let a = t.uav;
        let vel = rdv_cli::companion::setpoint::velocity(&a);
        let m = v.model();
        let g = t.ugv(m);
        let h = m.path.heading_at(g.arc_length);
        let wind = v.wind().total();
        let air = m.air_data_at(&t.error_state(m), &wind).airspeed;
        let d = PyDict::new(py);
        d.set_item("t", v.time())?;
        d.set_item("uav_position", a.position.to_vec())?;
        d.set_item("uav_velocity", vel.to_vec())?;
        d.set_item("roll", a.roll)?;
        d.set_item("flight_path", a.flight_path)?;
        d.set_item("course", a.course)?;
        d.set_item("airspeed", air)?;
        d.set_item("ugv_position", vec![g.position[0], g.position[1], 0.0])?;
        d.set_item(
            "ugv_velocity",
            vec![g.speed * h.cos(), g.speed * h.sin(), 0.0],
        )?;
        d.set_item("ugv_arc", g.arc_length)?;
        d.set_item("wind", vec![wind.north, wind.east, wind.down])?;
        Ok(d)
    }
}
