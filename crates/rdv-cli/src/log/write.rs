//! Writing a solution's MCAP log: schemas and channels, the scene, one
//! transform pair and one state record per knot, one message per
//! iteration, the run's metadata and the scenario file.

use super::foxglove::{
    attitude, enu, ns, transform, Color, KeyValue, LineStrip, SceneEntity, SceneUpdate, Sphere,
};
use super::schema::{
    solver_schema, state_schema, FRAME_TRANSFORM_SCHEMA, SCENE_UPDATE_SCHEMA, TOPICS,
};
use crate::error::Error;
use crate::files::write_atomic;
use crate::record::StateRecord;
use crate::solve::Solution;
use crate::summary::{Summary, Timing};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

/// An MCAP writer into memory.
pub(crate) type Writer = mcap::Writer<Cursor<Vec<u8>>>;

pub(crate) fn mcap_error(e: mcap::McapError) -> Error {
    Error::Internal(format!("MCAP: {e}"))
}

/// The channels of a log, by topic.
struct Channels {
    uav: u16,
    ugv: u16,
    scene: u16,
    state: u16,
    solver: u16,
}

/// A new MCAP writer into memory for about `messages` messages: zstd
/// chunks (level 1, single-threaded), no profile, library `rdv`.
pub(crate) fn writer(messages: usize) -> Result<Writer, Error> {
    // room for the compressed messages (about 50 bytes each) up front: a
    // buffer grown by doubling copies the log several times over
    let room = messages.saturating_mul(64).saturating_add(1 << 16);
    mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        // zstd level 1 on this thread: a third faster than the default
        // (level 3 on worker threads) and no larger on these logs; one
        // thread's output does not depend on the machine's core count
        .compression_level(1)
        .compression_threads(0)
        .profile("")
        .library("rdv")
        .create(Cursor::new(Vec::with_capacity(room)))
        .map_err(mcap_error)
}

/// Attaches TOML text (a scenario file) under `name`, at log time 0.
pub(crate) fn attach_toml(w: &mut Writer, name: &str, text: &str) -> Result<(), Error> {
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
pub(crate) fn foxglove_schemas(w: &mut Writer) -> Result<(u16, u16), Error> {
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

/// Writes one JSON message: `v` serialised straight to its bytes.
pub(crate) fn message<T: Serialize + ?Sized>(
    w: &mut Writer,
    channel: u16,
    sequence: u32,
    time: u64,
    v: &T,
) -> Result<(), Error> {
    let header = mcap::records::MessageHeader {
        channel_id: channel,
        sequence,
        log_time: time,
        publish_time: time,
    };
    let bytes = serde_json::to_vec(v).map_err(|e| Error::Internal(e.to_string()))?;
    w.write_to_known_channel(&header, &bytes)
        .map_err(mcap_error)
}

/// The scene: both paths as line strips and the rendezvous point.
fn scene(sol: &Solution, records: &[StateRecord]) -> SceneUpdate {
    let uav = records.iter().map(|r| enu(&r.uav_position())).collect();
    let ugv = records.iter().map(|r| enu(&r.ugv_position())).collect();
    let mut entity = SceneEntity::new(0.0, "paths");
    entity.metadata.push(KeyValue {
        key: "scenario".to_string(),
        value: sol.scenario.name.clone(),
    });
    if let Some(r) = sol.rendezvous {
        let t_r = sol.problem.descent.spec.t_m + r.time;
        let k = ((t_r / sol.problem.dt).round() as usize).min(records.len().saturating_sub(1));
        if let Some(rec) = records.get(k) {
            let gold = Color::rgb(1.0, 0.8, 0.0);
            entity
                .spheres
                .push(Sphere::at(&rec.ugv_position(), 3.0, gold));
        }
    }
    entity.lines = vec![
        LineStrip::new(uav, Color::rgb(0.2, 0.5, 1.0)),
        LineStrip::new(ugv, Color::rgb(0.9, 0.3, 0.2)),
    ];
    SceneUpdate::of(vec![entity])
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
        message(w, ch.state, seq, time, r)?;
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
        let mut v = serde_json::json!(c);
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
    let records = sol.records();
    let mut w = writer(3 * records.len() + sol.log.len())?;
    let ch = channels(&mut w)?;
    message(&mut w, ch.scene, 0, 0, &scene(sol, &records))?;
    knots(&mut w, &ch, sol, &records)?;
    for r in &sol.log {
        // solver iterations have no trajectory time: logged at 0, ordered by sequence
        message(&mut w, ch.solver, r.iteration as u32, 0, r)?;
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
