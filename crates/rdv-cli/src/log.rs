//! MCAP logs for Foxglove: writing a [`Solution`] and reading one back.
//!
//! Viewer convention: Foxglove's 3D panel is right-handed with `z` up, so
//! positions are logged in East-North-Up (`x = east`, `y = north`,
//! `z = -down`) and vehicle attitudes as forward-left-up bodies. The
//! `/rdv/state` messages keep the NED values of the SPEC.
//!
//! Channels (JSON messages with `jsonschema` schemas, zstd chunks):
//! `/tf/uav`, `/tf/ugv` (`foxglove.FrameTransform`, one per knot),
//! `/scene` (`foxglove.SceneUpdate`: both paths and the rendezvous point),
//! `/rdv/state` (one per knot), `/rdv/solver` (one per iteration); a
//! metadata record `rdv.run` and the scenario file as an attachment. Log
//! times are the trajectory's own times, so identical runs give identical files.

use crate::error::Error;
use crate::run::Solution;
use crate::summary::summary_json;
use rdv_core::constraints::CONSTRAINTS;
use rdv_core::model::{input, state, NU, NX};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

/// Foxglove's FrameTransform JSON schema (MIT, foxglove-sdk).
pub const FRAME_TRANSFORM_SCHEMA: &str = include_str!("../schemas/foxglove.FrameTransform.json");
/// Foxglove's SceneUpdate JSON schema (MIT, foxglove-sdk).
pub const SCENE_UPDATE_SCHEMA: &str = include_str!("../schemas/foxglove.SceneUpdate.json");

/// Topics written, in order.
pub const TOPICS: [&str; 5] = ["/tf/uav", "/tf/ugv", "/scene", "/rdv/state", "/rdv/solver"];

fn ns(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

fn stamp(t: f64) -> Value {
    let n = ns(t);
    json!({ "sec": n / 1_000_000_000, "nsec": n % 1_000_000_000 })
}

/// ENU point from NED.
fn enu(p: &[f64; 3]) -> Value {
    json!({ "x": p[1], "y": p[0], "z": -p[2] })
}

/// Quaternion of a forward-left-up body in ENU from NED heading, flight
/// path angle (nose up positive) and roll (right wing down positive).
fn attitude(heading: f64, flight_path: f64, roll: f64) -> Value {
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

fn state_schema() -> String {
    let mut props = serde_json::Map::new();
    props.insert(
        "t".into(),
        json!({"type": "number", "description": "time [s]"}),
    );
    for (n, u) in state::NAMES.iter().zip(state::UNITS.iter()) {
        props.insert(
            (*n).into(),
            json!({"type": "number", "description": format!("state, {u}")}),
        );
    }
    for (n, u) in input::NAMES.iter().zip(input::UNITS.iter()) {
        props.insert(
            (*n).into(),
            json!({"type": "number", "description": format!("input, {u}")}),
        );
    }
    for k in [
        "uav_north",
        "uav_east",
        "uav_down",
        "ugv_north",
        "ugv_east",
        "airspeed",
        "load_factor",
        "crab_angle",
        "uav_heading",
    ] {
        props.insert(k.into(), json!({"type": "number"}));
    }
    props.insert(
        "margins".into(),
        json!({"type": "object", "description": "scaled constraint margins -c_j (null where not applied)"}),
    );
    json!({"title": "rdv.State", "type": "object", "properties": props}).to_string()
}

fn solver_schema() -> String {
    json!({
        "title": "rdv.SolverIteration",
        "type": "object",
        "properties": {
            "iteration": {"type": "integer"}, "phase": {"type": "integer"}, "stage": {"type": "integer"},
            "eps": {"type": "number"}, "delta": {"type": "number"}, "cost": {"type": "number"},
            "barrier": {"type": "number"}, "decrement": {"type": "number"}, "step": {"type": "number"},
            "first_order": {"type": "boolean"}, "worst_violation": {"type": "number"},
            "knots": {"type": "integer"}
        }
    })
    .to_string()
}

/// A number as JSON, `null` when not finite (JSON has no NaN).
pub fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// The MCAP bytes of a solution.
pub fn mcap_bytes(sol: &Solution) -> Result<Vec<u8>, Error> {
    let err = |e: mcap::McapError| Error::Internal(format!("MCAP: {e}"));
    let opts = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("")
        .library("rdv");
    let mut w = opts.create(Cursor::new(Vec::new())).map_err(err)?;
    let tf = w
        .add_schema(
            "foxglove.FrameTransform",
            "jsonschema",
            FRAME_TRANSFORM_SCHEMA.as_bytes(),
        )
        .map_err(err)?;
    let scene = w
        .add_schema(
            "foxglove.SceneUpdate",
            "jsonschema",
            SCENE_UPDATE_SCHEMA.as_bytes(),
        )
        .map_err(err)?;
    let st = w
        .add_schema("rdv.State", "jsonschema", state_schema().as_bytes())
        .map_err(err)?;
    let so = w
        .add_schema(
            "rdv.SolverIteration",
            "jsonschema",
            solver_schema().as_bytes(),
        )
        .map_err(err)?;
    let meta = BTreeMap::new();
    let ch_uav = w.add_channel(tf, TOPICS[0], "json", &meta).map_err(err)?;
    let ch_ugv = w.add_channel(tf, TOPICS[1], "json", &meta).map_err(err)?;
    let ch_scene = w
        .add_channel(scene, TOPICS[2], "json", &meta)
        .map_err(err)?;
    let ch_state = w.add_channel(st, TOPICS[3], "json", &meta).map_err(err)?;
    let ch_solver = w.add_channel(so, TOPICS[4], "json", &meta).map_err(err)?;
    let write = |w: &mut mcap::Writer<Cursor<Vec<u8>>>, ch: u16, seq: u32, t: u64, v: &Value| {
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: seq,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&header, v.to_string().as_bytes())
            .map_err(err)
    };

    // the scene: both paths and the rendezvous point
    let signals: Vec<_> = (0..sol.t.len()).map(|k| sol.signals(k)).collect();
    let uav_pts: Vec<Value> = signals.iter().map(|s| enu(&s.uav_position)).collect();
    let ugv_pts: Vec<Value> = signals.iter().map(|s| enu(&s.ugv_position)).collect();
    let identity = json!({"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}});
    let line = |pts: Vec<Value>, rgba: [f64; 4]| {
        json!({
            "type": 0, "pose": identity, "thickness": 2.0, "scale_invariant": true, "points": pts,
            "color": {"r": rgba[0], "g": rgba[1], "b": rgba[2], "a": rgba[3]}, "colors": [], "indices": []
        })
    };
    let mut spheres = Vec::new();
    if let Some(r) = sol.rendezvous {
        let t_r = sol.problem.descent.spec.t_m + r.time;
        let k = ((t_r / sol.problem.dt).round() as usize).min(signals.len().saturating_sub(1));
        if let Some(s) = signals.get(k) {
            spheres.push(json!({
                "pose": {"position": enu(&s.ugv_position), "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
                "size": {"x": 3.0, "y": 3.0, "z": 3.0},
                "color": {"r": 1.0, "g": 0.8, "b": 0.0, "a": 1.0}
            }));
        }
    }
    let entity = json!({
        "timestamp": stamp(0.0), "frame_id": "world", "id": "paths", "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": false, "metadata": [{"key": "scenario", "value": sol.scenario.name}],
        "arrows": [], "cubes": [], "spheres": spheres, "cylinders": [],
        "lines": [line(uav_pts, [0.2, 0.5, 1.0, 1.0]), line(ugv_pts, [0.9, 0.3, 0.2, 1.0])],
        "triangles": [], "texts": [], "models": []
    });
    write(
        &mut w,
        ch_scene,
        0,
        0,
        &json!({"deletions": [], "entities": [entity]}),
    )?;

    for (k, (t, s)) in sol.t.iter().zip(signals.iter()).enumerate() {
        let seq = k as u32;
        let time = ns(*t);
        let uav_tf = json!({
            "timestamp": stamp(*t), "parent_frame_id": "world", "child_frame_id": "uav",
            "translation": enu(&s.uav_position),
            "rotation": attitude(s.uav_heading, s.uav_flight_path, s.uav_roll),
        });
        let ugv_tf = json!({
            "timestamp": stamp(*t), "parent_frame_id": "world", "child_frame_id": "ugv",
            "translation": enu(&s.ugv_position),
            "rotation": attitude(s.ugv_heading, 0.0, 0.0),
        });
        write(&mut w, ch_uav, seq, time, &uav_tf)?;
        write(&mut w, ch_ugv, seq, time, &ugv_tf)?;
        let mut m = serde_json::Map::new();
        m.insert("t".into(), json!(t));
        let x = sol.x.get(k).copied().unwrap_or([f64::NAN; NX]);
        let u = sol.u.get(k).copied().unwrap_or([f64::NAN; NU]);
        for (n, v) in state::NAMES.iter().zip(x.iter()) {
            m.insert((*n).into(), num(*v));
        }
        for (n, v) in input::NAMES.iter().zip(u.iter()) {
            m.insert((*n).into(), num(*v));
        }
        for (key, v) in [
            ("uav_north", s.uav_position[0]),
            ("uav_east", s.uav_position[1]),
            ("uav_down", s.uav_position[2]),
            ("ugv_north", s.ugv_position[0]),
            ("ugv_east", s.ugv_position[1]),
            ("airspeed", s.airspeed),
            ("load_factor", s.load_factor),
            ("crab_angle", s.crab_angle),
            ("uav_heading", s.uav_heading),
        ] {
            m.insert(key.into(), num(v));
        }
        let margins: serde_json::Map<String, Value> = CONSTRAINTS
            .iter()
            .zip(s.margins.iter())
            .map(|(c, v)| (c.name.to_string(), num(*v)))
            .collect();
        m.insert("margins".into(), Value::Object(margins));
        write(&mut w, ch_state, seq, time, &Value::Object(m))?;
    }
    for r in &sol.log {
        let v = json!({
            "iteration": r.iteration, "phase": r.phase, "stage": r.stage, "eps": num(r.eps), "delta": num(r.delta),
            "cost": num(r.cost), "barrier": num(r.barrier), "decrement": num(r.decrement), "step": num(r.step),
            "first_order": r.first_order, "worst_violation": num(r.worst_violation), "knots": r.knots,
        });
        // solver iterations have no trajectory time: logged at 0, ordered by sequence
        write(&mut w, ch_solver, r.iteration as u32, 0, &v)?;
    }
    let mut md = BTreeMap::new();
    md.insert("scenario".to_string(), sol.scenario.name.clone());
    md.insert("kaggr".to_string(), format!("{}", sol.k_aggr));
    md.insert("summary".to_string(), summary_json(sol, false).to_string());
    md.insert("settings".to_string(), format!("{:?}", sol.settings));
    #[cfg(feature = "certify")]
    if let Some(c) = &sol.certificate {
        let mut v = serde_json::to_value(c).map_err(|e| Error::Internal(e.to_string()))?;
        if let Some(m) = v.as_object_mut() {
            m.remove("time_s");
        }
        md.insert("certificate".to_string(), v.to_string());
    }
    md.insert(
        "rdv_version".to_string(),
        env!("CARGO_PKG_VERSION").to_string(),
    );
    w.write_metadata(&mcap::records::Metadata {
        name: "rdv.run".to_string(),
        metadata: md,
    })
    .map_err(err)?;
    w.attach(&mcap::Attachment {
        log_time: 0,
        create_time: 0,
        name: "scenario.toml".to_string(),
        media_type: "application/toml".to_string(),
        data: std::borrow::Cow::Borrowed(sol.scenario_text.as_bytes()),
    })
    .map_err(err)?;
    w.finish().map_err(err)?;
    Ok(w.into_inner().into_inner())
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, then a
/// rename, so a failure leaves nothing half-written.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    let io = |e: std::io::Error| Error::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let name = path
        .file_name()
        .ok_or_else(|| Error::Usage(format!("{}: not a file path", path.display())))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(".tmp");
    let tmp = path.with_file_name(tmp_name);
    std::fs::write(&tmp, bytes).map_err(io)?;
    if let Err(e) = std::fs::rename(&tmp, path) {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    Ok(())
}

/// Writes the MCAP log of `sol` to `path` (atomically).
pub fn write_mcap(sol: &Solution, path: &Path) -> Result<(), Error> {
    write_atomic(path, &mcap_bytes(sol)?)
}

/// What a log holds, read back.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LogContents {
    /// Message count per topic.
    pub counts: BTreeMap<String, usize>,
    /// Schema name per topic.
    pub schemas: BTreeMap<String, String>,
    /// Knot times \[s\].
    pub t: Vec<f64>,
    /// States.
    pub x: Vec<[f64; NX]>,
    /// Inputs.
    pub u: Vec<[f64; NU]>,
    /// The run summary (metadata `rdv.run`).
    pub summary: Value,
    /// The attached scenario file.
    pub scenario_text: String,
    /// The `/rdv/state` messages, in order.
    pub states: Vec<Value>,
    /// The `/rdv/solver` messages, in order.
    pub iterations: Vec<Value>,
}

/// Reads and verifies an MCAP log written by rdv.
pub fn read_mcap(path: &Path) -> Result<LogContents, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    let bad =
        |m: String| Error::Usage(format!("{}: not a valid rdv MCAP log: {m}", path.display()));
    let mut out = LogContents::default();
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| bad(e.to_string()))?;
    for msg in stream {
        let msg = msg.map_err(|e| bad(e.to_string()))?;
        let topic = msg.channel.topic.clone();
        *out.counts.entry(topic.clone()).or_insert(0) += 1;
        if let Some(s) = &msg.channel.schema {
            out.schemas.insert(topic.clone(), s.name.clone());
        }
        if topic == "/rdv/state" {
            let v: Value = serde_json::from_slice(&msg.data).map_err(|e| bad(e.to_string()))?;
            let get = |k: &str| v.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
            out.t.push(get("t"));
            out.x.push(std::array::from_fn(|i| get(state::NAMES[i])));
            out.u.push(std::array::from_fn(|i| get(input::NAMES[i])));
            out.states.push(v);
        } else if topic == "/rdv/solver" {
            out.iterations
                .push(serde_json::from_slice(&msg.data).map_err(|e| bad(e.to_string()))?);
        }
    }
    let summary = mcap::Summary::read(&bytes)
        .map_err(|e| bad(e.to_string()))?
        .ok_or_else(|| bad("no summary section".into()))?;
    for idx in &summary.metadata_indexes {
        let md = mcap::read::metadata(&bytes, idx).map_err(|e| bad(e.to_string()))?;
        if md.name == "rdv.run" {
            if let Some(s) = md.metadata.get("summary") {
                out.summary = serde_json::from_str(s).map_err(|e| bad(e.to_string()))?;
            }
        }
    }
    for idx in &summary.attachment_indexes {
        let a = mcap::read::attachment(&bytes, idx).map_err(|e| bad(e.to_string()))?;
        if a.name == "scenario.toml" {
            out.scenario_text = String::from_utf8_lossy(&a.data).into_owned();
        }
    }
    Ok(out)
}
