//! The MCAP log of a simulated flight: the flown vehicles, the true wind
//! and its parts, every plan as it took over, every replan, the touchdown.
//!
//! Channels: `/sim/tf/uav`, `/sim/tf/ugv` (`foxglove.FrameTransform`),
//! `/sim/state` ([`SimStateRecord`], one per control step), `/sim/wind`
//! ([`SimWindRecord`]), `/plan` (`foxglove.SceneUpdate`: the plan in force
//! as a line strip, replaced at each replan that took over, and the
//! touchdown as a sphere), `/replan` ([`ReplanRecord`]); metadata
//! `rdv.simulate` (the [`SimSummary`] without its wall-clock fields); the
//! scenario file as given (`scenario.toml`) and the scenario in effect
//! (`simulation.toml`, which flies the same flight again) as attachments. Identical inputs and seed give
//! identical files; with [`Timing::Include`] the replans' solve times are
//! logged too, and the file is then the machine's.

use super::foxglove::{
    attitude, enu, ns, transform, Color, LineStrip, SceneEntity, SceneUpdate, Sphere,
};
use super::schema::record_schema;
use super::write::{attach_toml, foxglove_schemas, mcap_error, message, writer, Writer};
use crate::error::Error;
use crate::files::write_atomic;
use crate::sim::flight::Sample;
use crate::sim::summary::SimSummary;
use crate::sim::Simulation;
use crate::summary::Timing;
use rdv_core::pronto::record::serde_support::nullable;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The attachment holding the scenario in effect
/// ([`Simulation::scenario_in_effect`]).
pub const SIMULATION_ATTACHMENT: &str = "simulation.toml";

/// Topics a simulation log has, in order.
pub const SIM_TOPICS: [&str; 6] = [
    "/sim/tf/uav",
    "/sim/tf/ugv",
    "/sim/state",
    "/sim/wind",
    "/plan",
    "/replan",
];

/// One control step of the flight, as logged on `/sim/state`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SimStateRecord {
    /// Time \[s\].
    pub t: f64,
    /// True height above the ground \[m\].
    pub height: f64,
    /// The plan's height at `t` \[m\].
    #[serde(with = "nullable")]
    pub plan_height: f64,
    /// True longitudinal error `e_x` \[m\].
    pub e_x: f64,
    /// True lateral error `e_y` (cross-track) \[m\].
    pub e_y: f64,
    /// True speed error `e_v` \[m/s\].
    pub e_v: f64,
    /// True course error `e_chi` \[rad\].
    pub e_chi: f64,
    /// The plan's `e_x` at `t` \[m\].
    #[serde(with = "nullable")]
    pub plan_e_x: f64,
    /// The plan's `e_y` at `t` \[m\].
    #[serde(with = "nullable")]
    pub plan_e_y: f64,
    /// True flight path angle \[rad\].
    pub flight_path: f64,
    /// True roll \[rad\].
    pub roll: f64,
    /// True UGV speed \[m/s\].
    pub v_g: f64,
    /// True airspeed \[m/s\].
    pub airspeed: f64,
    /// Load factor of the commanded lift in the true wind \[-\].
    pub load_factor: f64,
    /// Commanded thrust \[N\].
    pub u1: f64,
    /// Commanded roll rate \[rad/s\].
    pub u2: f64,
    /// Commanded lift coefficient \[-\].
    pub u3: f64,
    /// Commanded UGV acceleration \[m/s^2\].
    pub u4: f64,
    /// 1 while tracking the plan, 0 in a go-around.
    pub tracking: u8,
}

/// The true wind at the UAV and its estimate, on `/sim/wind` \[m/s, NED\].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct SimWindRecord {
    pub t: f64,
    pub north: f64,
    pub east: f64,
    pub down: f64,
    pub mean_north: f64,
    pub mean_east: f64,
    pub turbulence_north: f64,
    pub turbulence_east: f64,
    pub turbulence_down: f64,
    pub gust_north: f64,
    pub gust_east: f64,
    pub gust_down: f64,
    pub estimate_north: f64,
    pub estimate_east: f64,
    pub estimate_down: f64,
}

/// One replan, on `/replan`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReplanRecord {
    /// When \[s\].
    pub t: f64,
    /// The solver's status.
    pub status: String,
    /// Newton iterations.
    pub iterations: usize,
    /// The last decrement.
    #[serde(with = "nullable")]
    pub decrement: f64,
    /// The new plan's cost.
    #[serde(with = "nullable")]
    pub cost: f64,
    /// Whether its plan took over.
    pub used: bool,
    /// Whether it missed its deadline.
    pub deadline_missed: bool,
    /// Its wall-clock time \[s\] (only in logs written with timing).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solve_time_s: Option<f64>,
}

impl SimStateRecord {
    /// The record of one sample of `sim`'s flight.
    pub fn of(s: &Sample, sim: &Simulation) -> Self {
        use rdv_core::model::state::*;
        let p = &sim.flight.problem;
        let uav = &p.model.uav;
        let q = 0.5 * uav.air_density * s.airspeed * s.airspeed * uav.wing_area;
        Self {
            t: s.t,
            height: -s.x[EZ],
            plan_height: -s.x_plan[EZ],
            e_x: s.x[EX],
            e_y: s.x[EY],
            e_v: s.x[EV],
            e_chi: s.x[ECHI],
            plan_e_x: s.x_plan[EX],
            plan_e_y: s.x_plan[EY],
            flight_path: s.x[EGAMMA],
            roll: s.x[EPHI],
            v_g: s.x[VG],
            airspeed: s.airspeed,
            load_factor: q * s.u[2] / (uav.mass * uav.gravity),
            u1: s.u[0],
            u2: s.u[1],
            u3: s.u[2],
            u4: s.u[3],
            tracking: u8::from(s.tracking),
        }
    }
}

impl SimWindRecord {
    /// The record of one sample's wind.
    pub fn of(s: &Sample) -> Self {
        let w = &s.wind;
        let total = w.total();
        Self {
            t: s.t,
            north: total.north,
            east: total.east,
            down: total.down,
            mean_north: w.mean[0],
            mean_east: w.mean[1],
            turbulence_north: w.turbulence[0],
            turbulence_east: w.turbulence[1],
            turbulence_down: w.turbulence[2],
            gust_north: w.gust[0],
            gust_east: w.gust[1],
            gust_down: w.gust[2],
            estimate_north: s.wind_estimate[0],
            estimate_east: s.wind_estimate[1],
            estimate_down: s.wind_estimate[2],
        }
    }
}

/// The `/replan` records of `sim`; `timing` includes the solve times.
pub fn replan_records(sim: &Simulation, timing: Timing) -> Vec<ReplanRecord> {
    sim.flight
        .replans
        .iter()
        .map(|r| {
            let rep = &r.report;
            ReplanRecord {
                t: rep.time,
                status: rep.outcome.status.name().to_string(),
                iterations: rep.outcome.iterations,
                decrement: rep.outcome.decrement,
                cost: rep.outcome.cost,
                used: rep.used,
                deadline_missed: rep.deadline_missed,
                solve_time_s: (timing == Timing::Include).then_some(rep.solve_time),
            }
        })
        .collect()
}

/// The plans the loop flew, in order: `(t, path)` with the time each took
/// over \[s\] (0 for the first plan) and its UAV positions (NED \[m\]).
pub fn flown_plans(sim: &Simulation) -> Vec<(f64, &[[f64; 3]])> {
    let f = &sim.flight;
    let first = core::iter::once((0.0, f.first_path.as_slice()));
    first
        .chain(
            f.replans
                .iter()
                .filter(|r| r.report.used)
                .map(|r| (r.report.time, r.plan.as_slice())),
        )
        .collect()
}

/// The `/plan` scene: the plan in force as a line strip (`points` NED),
/// and, with `touchdown`, a sphere at that point.
pub(crate) fn plan_scene(t: f64, points: &[[f64; 3]], touchdown: Option<[f64; 3]>) -> SceneUpdate {
    let mut plan = SceneEntity::new(t, "plan");
    let green = Color::rgb(0.2, 0.8, 0.3);
    plan.lines
        .push(LineStrip::new(points.iter().map(enu).collect(), green));
    let mut entities = vec![plan];
    if let Some(p) = touchdown {
        let mut mark = SceneEntity::new(t, "touchdown");
        let orange = Color::rgb(1.0, 0.3, 0.1);
        mark.spheres.push(Sphere::at(&p, 1.0, orange));
        entities.push(mark);
    }
    SceneUpdate::of(entities)
}

/// The MCAP bytes of a simulation; `timing` logs the replans' solve times.
pub fn sim_mcap_bytes(sim: &Simulation, timing: Timing) -> Result<Vec<u8>, Error> {
    let f = &sim.flight;
    let mut w = writer(4 * f.samples.len() + 2 * f.replans.len())?;
    let ch = sim_channels(&mut w)?;
    write_samples(&mut w, &ch, sim)?;
    write_plans(&mut w, &ch, sim, timing)?;
    write_records(&mut w, sim)?;
    w.finish().map_err(mcap_error)?;
    Ok(w.into_inner().into_inner())
}

/// Adds the schemas and the channels of [`SIM_TOPICS`], in their order.
fn sim_channels(w: &mut Writer) -> Result<[u16; 6], Error> {
    let (tf, scene) = foxglove_schemas(w)?;
    let st = w
        .add_schema(
            "rdv.SimState",
            "jsonschema",
            record_schema::<SimStateRecord>("rdv.SimState").as_bytes(),
        )
        .map_err(mcap_error)?;
    let wi = w
        .add_schema(
            "rdv.SimWind",
            "jsonschema",
            record_schema::<SimWindRecord>("rdv.SimWind").as_bytes(),
        )
        .map_err(mcap_error)?;
    let rp = w
        .add_schema(
            "rdv.Replan",
            "jsonschema",
            b"{\"title\": \"rdv.Replan\", \"type\": \"object\"}",
        )
        .map_err(mcap_error)?;
    let meta = BTreeMap::new();
    let mut ch = [0u16; 6];
    for (c, (schema, topic)) in ch
        .iter_mut()
        .zip([tf, tf, st, wi, scene, rp].into_iter().zip(SIM_TOPICS))
    {
        *c = w
            .add_channel(schema, topic, "json", &meta)
            .map_err(mcap_error)?;
    }
    Ok(ch)
}

/// The control steps: both vehicles' transforms, `/sim/state`, `/sim/wind`.
fn write_samples(w: &mut Writer, ch: &[u16; 6], sim: &Simulation) -> Result<(), Error> {
    let f = &sim.flight;
    for (k, s) in f.samples.iter().enumerate() {
        let (seq, time) = (k as u32, ns(s.t));
        let uav = attitude(s.heading, s.uav.flight_path, s.uav.roll);
        let (ugv_pos, ugv_heading) = s.ugv;
        let ugv = attitude(ugv_heading, 0.0, 0.0);
        message(
            w,
            ch[0],
            seq,
            time,
            &transform(s.t, "uav", &s.uav.position, uav),
        )?;
        message(
            w,
            ch[1],
            seq,
            time,
            &transform(s.t, "ugv", &[ugv_pos[0], ugv_pos[1], 0.0], ugv),
        )?;
        message(w, ch[2], seq, time, &SimStateRecord::of(s, sim))?;
        message(w, ch[3], seq, time, &SimWindRecord::of(s))?;
    }
    Ok(())
}

/// `/plan` (the first plan, each plan that took over, the touchdown) and
/// `/replan`.
fn write_plans(
    w: &mut Writer,
    ch: &[u16; 6],
    sim: &Simulation,
    timing: Timing,
) -> Result<(), Error> {
    let f = &sim.flight;
    message(w, ch[4], 0, 0, &plan_scene(0.0, &f.first_path, None))?;
    let mut seq = 1;
    for (i, (r, rec)) in f
        .replans
        .iter()
        .zip(replan_records(sim, timing))
        .enumerate()
    {
        let rep = &r.report;
        message(w, ch[5], i as u32, ns(rep.time), &rec)?;
        if rep.used {
            message(
                w,
                ch[4],
                seq,
                ns(rep.time),
                &plan_scene(rep.time, &r.plan, None),
            )?;
            seq += 1;
        }
    }
    if let (Some(td), Some(last)) = (f.touchdown, f.samples.last()) {
        let t = f.problem.descent.spec.t_m + td.time;
        let last_plan = f
            .replans
            .iter()
            .rev()
            .find(|r| r.report.used)
            .map_or(&f.first_path, |r| &r.plan);
        message(
            w,
            ch[4],
            seq,
            ns(t),
            &plan_scene(t, last_plan, Some(last.uav.position)),
        )?;
    }
    Ok(())
}

/// The metadata (the summary) and the attachments (the scenario as given,
/// the scenario in effect).
fn write_records(w: &mut Writer, sim: &Simulation) -> Result<(), Error> {
    let mut md = BTreeMap::new();
    md.insert("scenario".to_string(), sim.scenario.name.clone());
    md.insert("kaggr".to_string(), format!("{}", sim.k_aggr));
    md.insert(
        "summary".to_string(),
        SimSummary::of(sim, Timing::Exclude).to_value().to_string(),
    );
    md.insert(
        "rdv_version".to_string(),
        env!("CARGO_PKG_VERSION").to_string(),
    );
    w.write_metadata(&mcap::records::Metadata {
        name: "rdv.simulate".to_string(),
        metadata: md,
    })
    .map_err(mcap_error)?;
    attach_toml(w, "scenario.toml", &sim.scenario_text)?;
    attach_toml(w, SIMULATION_ATTACHMENT, &sim.scenario_in_effect()?)?;
    Ok(())
}

/// Writes a simulation's MCAP log to `path` (atomically).
pub fn write_sim_mcap(sim: &Simulation, path: &Path, timing: Timing) -> Result<(), Error> {
    write_atomic(path, &sim_mcap_bytes(sim, timing)?)
}
