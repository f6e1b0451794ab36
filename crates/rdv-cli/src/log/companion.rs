//! The MCAP log of `rdv companion` (docs/companion.md, "Log"), written when
//! the companion stops (also on SIGINT/SIGTERM), under a temporary name
//! then renamed. Log times are the companion's clock since its start.
//!
//! Channels: `/companion/tf/uav`, `/companion/tf/ugv`
//! (`foxglove.FrameTransform`, the estimated vehicles in the local NED
//! frame, one per setpoint), `/companion/state` ([`CompanionStateRecord`]),
//! `/plan` (`foxglove.SceneUpdate`: each plan as it took over), `/replan`
//! ([`ReplanRecord`], as `rdv simulate` logs it), `/mavlink/rx`
//! ([`RxRecord`]: every message received), `/mavlink/tx` ([`TxRecord`]:
//! every setpoint pair sent), `/companion/status` (every `STATUSTEXT`);
//! metadata `rdv.companion` (the receive counters, the settings) and the
//! scenario file as an attachment.

use super::foxglove::{attitude, ns, transform};
use super::sim::{plan_scene, ReplanRecord};
use super::write::{attach_toml, foxglove_schemas, mcap_error, message, writer, Writer};
use crate::companion::run::Event;
use crate::companion::setpoint::Setpoints;
use crate::companion::telemetry::{Counters, Received};
use crate::error::Error;
use crate::files::write_atomic;
use rdv_core::model::state;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Topics of a companion log, in order.
pub const COMPANION_TOPICS: [&str; 8] = [
    "/companion/tf/uav",
    "/companion/tf/ugv",
    "/companion/state",
    "/plan",
    "/replan",
    "/mavlink/rx",
    "/mavlink/tx",
    "/companion/status",
];

/// One setpoint tick, on `/companion/state`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct CompanionStateRecord {
    /// Time \[s\].
    pub t: f64,
    /// The phase's text (`tracking`, `landing`, `go-around`, ...).
    pub phase: String,
    /// Estimated height above the ground \[m\] (null in a go-around).
    pub height: Option<f64>,
    /// Estimated `e_x` \[m\].
    pub e_x: Option<f64>,
    /// Estimated `e_y` \[m\].
    pub e_y: Option<f64>,
    /// Estimated `e_v` \[m/s\].
    pub e_v: Option<f64>,
    /// The plan's height at `t` \[m\].
    pub plan_height: Option<f64>,
    /// The plan's `e_x` at `t` \[m\].
    pub plan_e_x: Option<f64>,
    /// The plan's `e_y` at `t` \[m\].
    pub plan_e_y: Option<f64>,
}

/// A received message, on `/mavlink/rx`.
#[derive(Clone, Debug, Serialize)]
pub struct RxRecord {
    /// When \[s\].
    pub t: f64,
    /// Sender's system id.
    pub system_id: u32,
    /// Sender's component id.
    pub component_id: u8,
    /// What became of it (`accepted`, `other_system`, `unused`, `out_of_order`, `non_finite`).
    pub outcome: &'static str,
    /// The message, as rust-mavlink serialises it (`type` its name).
    pub message: mavlink::dialects::common::MavMessage,
}

/// The setpoints sent at one tick, on `/mavlink/tx` (local NED).
#[derive(Clone, Debug, Serialize)]
pub struct TxRecord {
    /// When \[s\].
    pub t: f64,
    /// Both vehicles' setpoints.
    pub setpoints: Setpoints,
}

/// A `STATUSTEXT` sent, on `/companion/status`.
#[derive(Clone, Debug, Serialize)]
pub struct StatusRecord {
    /// When \[s\].
    pub t: f64,
    /// Its text.
    pub text: String,
}

fn outcome_name(r: Received) -> &'static str {
    match r {
        Received::Accepted(_) => "accepted",
        Received::OtherSystem => "other_system",
        Received::Unused => "unused",
        Received::OutOfOrder => "out_of_order",
        Received::NonFinite => "non_finite",
    }
}

/// The log being gathered (in memory, zstd chunks).
pub struct CompanionLog {
    w: Writer,
    ch: [u16; 8],
    seq: [u32; 8],
}

impl CompanionLog {
    /// A new log with its schemas and channels.
    pub fn new() -> Result<Self, Error> {
        let mut w = writer(1 << 16)?;
        let (tf, scene) = foxglove_schemas(&mut w)?;
        let mut object = |name: &str| {
            let schema = format!("{{\"title\": \"{name}\", \"type\": \"object\"}}");
            w.add_schema(name, "jsonschema", schema.as_bytes())
                .map_err(mcap_error)
        };
        let schemas = [
            tf,
            tf,
            object("rdv.CompanionState")?,
            scene,
            object("rdv.Replan")?,
            object("rdv.MavlinkRx")?,
            object("rdv.MavlinkTx")?,
            object("rdv.Status")?,
        ];
        let meta = BTreeMap::new();
        let mut ch = [0u16; 8];
        for (c, (schema, topic)) in ch.iter_mut().zip(schemas.into_iter().zip(COMPANION_TOPICS)) {
            *c = w
                .add_channel(schema, topic, "json", &meta)
                .map_err(mcap_error)?;
        }
        Ok(Self { w, ch, seq: [0; 8] })
    }

    fn put<T: Serialize>(&mut self, i: usize, t: f64, v: &T) -> Result<(), Error> {
        let (Some(&ch), Some(seq)) = (self.ch.get(i), self.seq.get_mut(i)) else {
            return Ok(());
        };
        message(&mut self.w, ch, *seq, ns(t.max(0.0)), v)?;
        *seq += 1;
        Ok(())
    }

    /// Logs one event.
    pub fn record(&mut self, e: Event) -> Result<(), Error> {
        match e {
            Event::Received {
                t,
                header,
                message,
                outcome,
            } => self.put(
                5,
                t,
                &RxRecord {
                    t,
                    system_id: header.system_id,
                    component_id: header.component_id,
                    outcome: outcome_name(outcome),
                    message: *message,
                },
            ),
            Event::Sent {
                t,
                setpoints,
                estimate,
                phase,
            } => self.sent(t, setpoints, estimate, &phase),
            Event::Status { t, text } => self.put(7, t, &StatusRecord { t, text }),
            Event::Plan { t, path } => self.put(3, t, &plan_scene(t, &path, None)),
            Event::Replan { t, report } => {
                let o = &report.outcome;
                let rec = ReplanRecord {
                    t,
                    status: o.status.name().to_string(),
                    iterations: o.iterations,
                    decrement: o.decrement,
                    cost: o.cost,
                    used: report.used,
                    deadline_missed: report.deadline_missed,
                    solve_time_s: Some(report.solve_time),
                };
                self.put(4, t, &rec)
            }
        }
    }

    fn sent(
        &mut self,
        t: f64,
        setpoints: Setpoints,
        estimate: Option<(crate::companion::telemetry::Estimate, [f64; 9])>,
        phase: &crate::companion::phase::Phase,
    ) -> Result<(), Error> {
        let (_, text) = phase.status_text();
        let name = text.trim_start_matches("rdv: ").to_string();
        let mut rec = CompanionStateRecord {
            t,
            phase: name,
            ..Default::default()
        };
        if let Some((e, plan)) = estimate {
            let x = e.x;
            rec.height = Some(-x[state::EZ]);
            rec.e_x = Some(x[state::EX]);
            rec.e_y = Some(x[state::EY]);
            rec.e_v = Some(x[state::EV]);
            rec.plan_height = Some(-plan[state::EZ]);
            rec.plan_e_x = Some(plan[state::EX]);
            rec.plan_e_y = Some(plan[state::EY]);
        }
        if let Some(p) = setpoints.uav.position {
            let v = setpoints.uav.velocity;
            let heading = libm::atan2(v[1], v[0]);
            let q = attitude(heading, 0.0, 0.0);
            self.put(0, t, &transform(t, "uav", &p, q))?;
        }
        if let Some(p) = setpoints.ugv.position {
            let v = setpoints.ugv.velocity;
            let q = attitude(libm::atan2(v[1], v[0]), 0.0, 0.0);
            self.put(1, t, &transform(t, "ugv", &p, q))?;
        }
        self.put(2, t, &rec)?;
        self.put(6, t, &TxRecord { t, setpoints })
    }

    /// Finishes the log with its metadata and the scenario, and writes it
    /// to `path` (atomically).
    pub fn finish(
        mut self,
        path: &Path,
        counters: &Counters,
        settings: &BTreeMap<String, String>,
        scenario_text: &str,
    ) -> Result<(), Error> {
        let mut md = settings.clone();
        md.insert(
            "counters".into(),
            serde_json::to_string(counters).map_err(|e| Error::Internal(e.to_string()))?,
        );
        md.insert("rdv_version".into(), env!("CARGO_PKG_VERSION").into());
        self.w
            .write_metadata(&mcap::records::Metadata {
                name: "rdv.companion".into(),
                metadata: md,
            })
            .map_err(mcap_error)?;
        attach_toml(&mut self.w, "scenario.toml", scenario_text)?;
        self.w.finish().map_err(mcap_error)?;
        write_atomic(path, &self.w.into_inner().into_inner())
    }
}

/// A companion log's contents, as `rdv inspect` reads them.
#[derive(Clone, Debug, PartialEq)]
pub struct CompanionLogContents {
    /// Message count per topic.
    pub counts: BTreeMap<String, usize>,
    /// Schema name per topic.
    pub schemas: BTreeMap<String, String>,
    /// The metadata `rdv.companion`: the settings, and `counters` parsed.
    pub summary: serde_json::Value,
    /// The scenario file flown (attachment `scenario.toml`).
    pub scenario_text: String,
}

/// A companion's log from its checked container: the metadata with its
/// counters, the scenario attached and parseable, every message JSON, and
/// one `/companion/state` and one `/mavlink/tx` message per setpoint tick.
/// The error names the first defect.
pub fn companion_log(c: &super::container::Container) -> Result<CompanionLogContents, String> {
    let md = c
        .metadata("rdv.companion")
        .ok_or("no companion metadata (rdv.companion)")?;
    let counters: serde_json::Value = serde_json::from_str(
        md.get("counters")
            .ok_or("no counters in the companion metadata")?,
    )
    .map_err(|e| format!("the companion's counters: {e}"))?;
    let mut summary = serde_json::Map::new();
    for (k, v) in md {
        if k != "counters" {
            summary.insert(k.clone(), serde_json::Value::String(v.clone()));
        }
    }
    summary.insert("counters".into(), counters);
    let scenario_text = super::read::attached_scenario(c, "scenario.toml")?;
    for (i, m) in c.messages.iter().enumerate() {
        serde_json::from_slice::<serde_json::Value>(&m.data)
            .map_err(|e| format!("{} message {i}: {e}", m.topic))?;
    }
    let counts = c.counts();
    let ticks = counts.get("/mavlink/tx").copied().unwrap_or(0);
    super::read::check_counts(
        &counts,
        &[(
            "/companion/state",
            ticks,
            "one per setpoint tick of /mavlink/tx",
        )],
        "the companion log",
    )?;
    Ok(CompanionLogContents {
        counts,
        schemas: c.schemas.clone(),
        summary: serde_json::Value::Object(summary),
        scenario_text,
    })
}
