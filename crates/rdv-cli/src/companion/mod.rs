//! `rdv companion` (docs/companion.md): the onboard loop of rdv-core on a
//! companion computer beside the UAV's autopilot, over MAVLink (common
//! dialect, rust-mavlink). It reads both vehicles' telemetry
//! ([`telemetry`]), places the scenario in their shared local frame at
//! engagement ([`frame`]), plans, replans and monitors on its own thread,
//! and streams setpoints ([`setpoint`]) at a fixed rate on another, which
//! reads a copy of the plan in force and never waits for the solver; every
//! change of [`phase`] is announced by `STATUSTEXT`. [`mission`] is what it
//! flies, [`run`] the threads.

pub mod frame;
pub mod mission;
pub mod phase;
pub mod run;
pub mod setpoint;
pub mod telemetry;

use crate::error::Error;

/// How the companion talks to the vehicles.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkSettings {
    /// The MAVLink address in rust-mavlink's forms (`udpin:0.0.0.0:14540`,
    /// `udpout:HOST:PORT`, `serial:/dev/ttyAMA0:921600`).
    pub address: String,
    /// The UAV's system id.
    pub uav_sysid: u8,
    /// The UGV's system id.
    pub ugv_sysid: u8,
    /// The setpoint stream's rate \[Hz\], 10 to 50.
    pub rate: f64,
    /// Telemetry older than this aborts the landing \[s\].
    pub telemetry_timeout: f64,
    /// Fresh telemetry from both vehicles for this long engages \[s\].
    pub engage_after: f64,
}

impl Default for LinkSettings {
    fn default() -> Self {
        Self {
            address: "udpin:0.0.0.0:14540".into(),
            uav_sysid: 1,
            ugv_sysid: 2,
            rate: 20.0,
            telemetry_timeout: 0.5,
            engage_after: 1.0,
        }
    }
}

/// The component id rdv sends as (`MAV_COMP_ID_ONBOARD_COMPUTER`), with
/// the UAV's system id: rdv is a component of the UAV.
pub const COMPONENT_ID: u8 = 191;

impl LinkSettings {
    /// Checks the settings, naming the flag and its range.
    pub fn check(&self) -> Result<(), Error> {
        if !(self.rate.is_finite() && (10.0..=50.0).contains(&self.rate)) {
            return Err(Error::input("--rate", self.rate, "10 <= rate <= 50 [Hz]"));
        }
        let t = self.telemetry_timeout;
        if !(t.is_finite() && (0.05..=10.0).contains(&t)) {
            return Err(Error::input(
                "--telemetry-timeout",
                t,
                "0.05 <= timeout <= 10 [s]",
            ));
        }
        if self.uav_sysid == self.ugv_sysid {
            return Err(Error::Usage(format!(
                "--uav-sysid and --ugv-sysid are both {}: the vehicles need two system ids",
                self.uav_sysid
            )));
        }
        for (name, id) in [
            ("--uav-sysid", self.uav_sysid),
            ("--ugv-sysid", self.ugv_sysid),
        ] {
            if id == 0 {
                return Err(Error::input(name, 0.0, "1 <= system id <= 255"));
            }
        }
        Ok(())
    }
}
