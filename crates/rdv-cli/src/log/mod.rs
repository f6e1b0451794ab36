//! MCAP logs for Foxglove: the topics and schemas ([`schema`]), Foxglove's
//! message types as written ([`foxglove`]), writing a
//! [`Solution`](crate::solve::Solution) ([`mod@write`]) and reading a log back
//! ([`mod@read`]); a simulated flight's log ([`sim`], [`sim_read`]); the
//! checks of the MCAP container ([`container`], with [`layout`] the record
//! layouts) and of either kind of log
//! ([`mod@open`]) that every reader goes through; whether a default-named log
//! may be replaced ([`guard`]).
//!
//! Viewer convention: Foxglove's 3D panel is right-handed with `z` up, so
//! positions are logged in East-North-Up (`x = east`, `y = north`,
//! `z = -down`) and vehicle attitudes as forward-left-up bodies. The
//! `/rdv/state` messages keep the NED values of model.md.
//!
//! Channels (JSON messages with `jsonschema` schemas, zstd chunks):
//! `/tf/uav`, `/tf/ugv` (`foxglove.FrameTransform`, one per knot),
//! `/scene` (`foxglove.SceneUpdate`: both paths and the rendezvous point),
//! `/rdv/state` ([`StateRecord`](crate::record::StateRecord), one per
//! knot), `/rdv/solver` ([`IterationRecord`](rdv_core::pronto::IterationRecord),
//! one per iteration); a metadata record `rdv.run` holding the
//! [`Summary`](crate::summary::Summary), and the scenario file as an
//! attachment. Log times are the trajectory's own times, so identical runs
//! give identical files.

pub mod companion;
pub mod container;
pub mod foxglove;
pub mod guard;
pub mod layout;
pub mod open;
pub mod read;
pub mod schema;
pub mod sim;
pub mod sim_read;
pub mod write;

pub use open::{open, verify_bytes, Log, LogKind};
pub use read::{logged_trajectory, read_mcap, LogContents};
pub use schema::{FRAME_TRANSFORM_SCHEMA, SCENE_UPDATE_SCHEMA, TOPICS};
pub use write::{mcap_bytes, write_mcap};
