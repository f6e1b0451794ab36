//! Writing a solution's MCAP log: schemas and channels, the scene, one
//! transform pair and one state record per knot, one message per
//! iteration, the run's metadata and the scenario file.

use super::schema::{
    solver_schema, state_schema, FRAME_TRANSFORM_SCHEMA, SCENE_UPDATE_SCHEMA, TOPICS,
};
use crate::error::Error;
use crate::files::write_atomic;
use crate::record::StateRecord;
use crate::solve::Solution;
use crate::summary::{Summary, Timing};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

/// An MCAP writer into memory.
pub(super) type Writer = mcap::Writer<Cursor<Vec<u8>>>;

pub(super) fn mcap_error(e: mcap::McapError) -> Error {
    Error::Internal(format!("MCAP: {e}"))
}

pub(super) fn ns(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

pub(super) fn stamp(t: f64) -> Value {
    let n = ns(t);
    json!({ "sec": n / 1_000_000_000, "nsec": n % 1_000_000_000 })
}

/// ENU point from NED.
pub(super) fn enu(p: &[f64; 3]) -> Value {
    json!({ "x": p[1], "y": p[0], "z": -p[2] })
}

/// Quaternion of a forward-left-up body in ENU from NED heading, flight
/// path angle (nose up positive) and roll (right wing down positive).
pub(super) fn attitude(heading: f64, flight_path: f64, roll: f64) -> Value {
    let yaw = std::f64::consts::FRAC_PI_2 - heading;
    let (cy, sy) = ((0.5 * yaw).cos(), (0.5 * yaw).sin());
    let (cp, sp) = ((-0.5 * flight_path).cos(), (-0.5 * flight_path).sin());
    let (cr, sr) = ((0.5 * roll).cos(), (0.5 * roll).sin());
    // q = q_z(yaw) q_y(pitch) q_x(roll)
    json!({
        "x": cy * cp * sr - sy * sp * cr,
        "y": cy * sp * cr + sy * cp * sr,
        "z": sy * cp * cr - cy * sp * sr,
        "w": cy * cp * cr + sy * sp * sr,
    })
}

/// The channels of a log, by topic.
struct Channels {
    uav: u16,
    ugv: u16,
    scene: u16,
    state: u16,
    solver: u16,
}

/// A new MCAP writer into memory: zstd chunks, no profile, library `rdv`.
pub(super) fn writer() -> Result<Writer, Error> {
    mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("")
        .library("rdv")
        .create(Cursor::new(Vec::new()))
        .map_err(mcap_error)
}

/// Attaches TOML text (a scenario file) under `name`, at log time 0.
pub(super) fn attach_toml(w: &mut Writer, name: &str, text: &str) -> Result<(), Error> {
    w.attach(&mcap::Attachment {
        log_time: 0,
        create_time: 0,
        name: name.to_string(),
        media_type: "application/toml".to_string(),
        data: std::borrow::Cow::Borrowed(text.as_bytes()),
    })
    .map_err(mcap_error)
}

/// Adds Foxglove's two schemas: `(FrameTransform, SceneUpdate)` ids.
pub(super) fn foxglove_schemas(w: &mut Writer) -> Result<(u16, u16), Error> {
    let tf = w
        .add_schema(
            "foxglove.FrameTransform",
            "jsonschema",
            FRAME_TRANSFORM_SCHEMA.as_bytes(),
        )
        .map_err(mcap_error)?;
    let scene = w
        .add_schema(
            "foxglove.SceneUpdate",
            "jsonschema",
            SCENE_UPDATE_SCHEMA.as_bytes(),
        )
        .map_err(mcap_error)?;
    Ok((tf, scene))
}

/// Adds the schemas and the channels of [`TOPICS`].
fn channels(w: &mut Writer) -> Result<Channels, Error> {
    let (tf, scene) = foxglove_schemas(w)?;
    let st = w
        .add_schema("rdv.State", "jsonschema", state_schema().as_bytes())
        .map_err(mcap_error)?;
    let so = w
        .add_schema(
            "rdv.SolverIteration",
            "jsonschema",
            solver_schema().as_bytes(),
        )
        .map_err(mcap_error)?;
    let meta = BTreeMap::new();
    let mut add = |schema, topic| {
        w.add_channel(schema, topic, "json", &meta)
            .map_err(mcap_error)
    };
    Ok(Channels {
        uav: add(tf, TOPICS[0])?,
        ugv: add(tf, TOPICS[1])?,
        scene: add(scene, TOPICS[2])?,
        state: add(st, TOPICS[3])?,
        solver: add(so, TOPICS[4])?,
    })
}

/// Writes one JSON message.
pub(super) fn message(
    w: &mut Writer,
    channel: u16,
    sequence: u32,
    time: u64,
    v: &Value,
) -> Result<(), Error> {
    let header = mcap::records::MessageHeader {
        channel_id: channel,
        sequence,
        log_time: time,
        publish_time: time,
    };
    w.write_to_known_channel(&header, v.to_string().as_bytes())
        .map_err(mcap_error)
}

/// The scene: both paths as line strips and the rendezvous point.
fn scene(sol: &Solution, records: &[StateRecord]) -> Value {
    let identity = json!({"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}});
    let line = |pts: Vec<Value>, rgba: [f64; 4]| {
        json!({
            "type": 0, "pose": identity, "thickness": 2.0, "scale_invariant": true, "points": pts,
            "color": {"r": rgba[0], "g": rgba[1], "b": rgba[2], "a": rgba[3]}, "colors": [], "indices": []
        })
    };
    let uav = records.iter().map(|r| enu(&r.uav_position())).collect();
    let ugv = records.iter().map(|r| enu(&r.ugv_position())).collect();
    let mut spheres = Vec::new();
    if let Some(r) = sol.rendezvous {
        let t_r = sol.problem.descent.spec.t_m + r.time;
        let k = ((t_r / sol.problem.dt).round() as usize).min(records.len().saturating_sub(1));
        if let Some(rec) = records.get(k) {
            spheres.push(json!({
                "pose": {"position": enu(&rec.ugv_position()), "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
                "size": {"x": 3.0, "y": 3.0, "z": 3.0},
                "color": {"r": 1.0, "g": 0.8, "b": 0.0, "a": 1.0}
            }));
        }
    }
    let entity = json!({
        "timestamp": stamp(0.0), "frame_id": "world", "id": "paths", "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": false, "metadata": [{"key": "scenario", "value": sol.scenario.name}],
        "arrows": [], "cubes": [], "spheres": spheres, "cylinders": [],
        "lines": [line(uav, [0.2, 0.5, 1.0, 1.0]), line(ugv, [0.9, 0.3, 0.2, 1.0])],
        "triangles": [], "texts": [], "models": []
    });
    json!({"deletions": [], "entities": [entity]})
}

/// A vehicle's transform from the world frame at time `t` \[s\].
pub(super) fn transform(t: f64, child: &str, position: &[f64; 3], rotation: Value) -> Value {
    json!({
        "timestamp": stamp(t), "parent_frame_id": "world", "child_frame_id": child,
        "translation": enu(position), "rotation": rotation,
    })
}

/// Each knot's transforms and state record.
fn knots(
    w: &mut Writer,
    ch: &Channels,
    sol: &Solution,
    records: &[StateRecord],
) -> Result<(), Error> {
    let path = &sol.problem.model.path;
    for (k, r) in records.iter().enumerate() {
        let (seq, time) = (k as u32, ns(r.t));
        let uav = attitude(r.uav_heading, r.e_gamma, r.e_phi);
        let ugv = attitude(path.heading_at(r.s_g), 0.0, 0.0);
        message(
            w,
            ch.uav,
            seq,
            time,
            &transform(r.t, "uav", &r.uav_position(), uav),
        )?;
        message(
            w,
            ch.ugv,
            seq,
            time,
            &transform(r.t, "ugv", &r.ugv_position(), ugv),
        )?;
        let state = serde_json::to_value(r).map_err(|e| Error::Internal(e.to_string()))?;
        message(w, ch.state, seq, time, &state)?;
    }
    Ok(())
}

/// The `rdv.run` metadata: scenario, `k_aggr`, the summary (without its
/// wall-clock fields), the settings, the certificate if made, the version.
fn run_metadata(sol: &Solution) -> Result<BTreeMap<String, String>, Error> {
    let mut md = BTreeMap::new();
    md.insert("scenario".to_string(), sol.scenario.name.clone());
    md.insert("kaggr".to_string(), format!("{}", sol.k_aggr));
    md.insert(
        "summary".to_string(),
        Summary::of(sol, Timing::Exclude).to_value().to_string(),
    );
    md.insert("settings".to_string(), format!("{:?}", sol.settings));
    #[cfg(feature = "certify")]
    if let Some(c) = &sol.certificate {
        // the certificate as made, less its own wall-clock time
        let mut v = json!(c);
        if let Some(m) = v.as_object_mut() {
            m.remove("time_s");
        }
        md.insert("certificate".to_string(), v.to_string());
    }
    md.insert(
        "rdv_version".to_string(),
        env!("CARGO_PKG_VERSION").to_string(),
    );
    Ok(md)
}

/// The MCAP bytes of a solution.
pub fn mcap_bytes(sol: &Solution) -> Result<Vec<u8>, Error> {
    let mut w = writer()?;
    let ch = channels(&mut w)?;
    let records = sol.records();
    message(&mut w, ch.scene, 0, 0, &scene(sol, &records))?;
    knots(&mut w, &ch, sol, &records)?;
    for r in &sol.log {
        let v = serde_json::to_value(r).map_err(|e| Error::Internal(e.to_string()))?;
        // solver iterations have no trajectory time: logged at 0, ordered by sequence
        message(&mut w, ch.solver, r.iteration as u32, 0, &v)?;
    }
    let metadata = run_metadata(sol)?;
    w.write_metadata(&mcap::records::Metadata {
        name: "rdv.run".to_string(),
        metadata,
    })
    .map_err(mcap_error)?;
    attach_toml(&mut w, "scenario.toml", &sol.scenario_text)?;
    w.finish().map_err(mcap_error)?;
    Ok(w.into_inner().into_inner())
}

/// Writes the MCAP log of `sol` to `path` (atomically).
pub fn write_mcap(sol: &Solution, path: &Path) -> Result<(), Error> {
    write_atomic(path, &mcap_bytes(sol)?)
}
