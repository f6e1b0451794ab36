//! The log's topics and message schemas: Foxglove's own for the 3D panel,
//! and for rdv's records a JSON schema made from the records' own keys.

use crate::record::StateRecord;
use rdv_core::model::{input, state};
use rdv_core::pronto::IterationRecord;
use serde_json::{json, Map, Value};

/// Foxglove's FrameTransform JSON schema (MIT, foxglove-sdk).
pub const FRAME_TRANSFORM_SCHEMA: &str = include_str!("../../schemas/foxglove.FrameTransform.json");
/// Foxglove's SceneUpdate JSON schema (MIT, foxglove-sdk).
pub const SCENE_UPDATE_SCHEMA: &str = include_str!("../../schemas/foxglove.SceneUpdate.json");

/// Topics written, in order.
pub const TOPICS: [&str; 5] = ["/tf/uav", "/tf/ugv", "/scene", "/rdv/state", "/rdv/solver"];

/// The keys of a record's JSON form, with their values.
fn keys<T: serde::Serialize>(record: &T) -> Map<String, Value> {
    match serde_json::to_value(record) {
        Ok(Value::Object(m)) => m,
        _ => Map::new(),
    }
}

/// The `rdv.State` schema: every key of a [`StateRecord`].
pub fn state_schema() -> String {
    let index = |names: &[&str], k: &str| names.iter().position(|n| *n == k);
    let props: Map<String, Value> = keys(&StateRecord::default())
        .into_iter()
        .map(|(k, _)| {
            let v = if k == "t" {
                json!({"type": "number", "description": "time [s]"})
            } else if let Some(i) = index(&state::NAMES, &k) {
                let unit = state::UNITS.get(i).copied().unwrap_or("");
                json!({"type": "number", "description": format!("state, {unit}")})
            } else if let Some(i) = index(&input::NAMES, &k) {
                let unit = input::UNITS.get(i).copied().unwrap_or("");
                json!({"type": "number", "description": format!("input, {unit}")})
            } else if k == "margins" {
                json!({"type": "object", "description": "scaled constraint margins -c_j (null where not applied)"})
            } else {
                json!({"type": "number"})
            };
            (k, v)
        })
        .collect();
    json!({"title": "rdv.State", "type": "object", "properties": props}).to_string()
}

/// A JSON schema titled `title` listing every key of a record of type `T`
/// with its JSON type (from the record's default value).
pub fn record_schema<T: serde::Serialize + Default>(title: &str) -> String {
    let props: Map<String, Value> = keys(&T::default())
        .into_iter()
        .map(|(k, v)| {
            let kind = match v {
                Value::Bool(_) => "boolean",
                Value::Number(n) if n.is_u64() => "integer",
                _ => "number",
            };
            (k, json!({ "type": kind }))
        })
        .collect();
    json!({"title": title, "type": "object", "properties": props}).to_string()
}

/// The `rdv.SolverIteration` schema: every key of an [`IterationRecord`].
pub fn solver_schema() -> String {
    record_schema::<IterationRecord>("rdv.SolverIteration")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The schemas name every key a record writes, with its JSON type.
    #[test]
    fn schemas_list_the_records_keys() {
        let s: Value = serde_json::from_str(&state_schema()).unwrap_or_default();
        assert_eq!(s["properties"]["e_x"]["description"], "state, m");
        assert_eq!(s["properties"]["u1"]["description"], "input, N");
        assert_eq!(s["properties"].as_object().map(Map::len), Some(24));
        let s: Value = serde_json::from_str(&solver_schema()).unwrap_or_default();
        assert_eq!(s["properties"]["iteration"]["type"], "integer");
        assert_eq!(s["properties"]["phase"]["type"], "integer");
        assert_eq!(s["properties"]["first_order"]["type"], "boolean");
        assert_eq!(s["properties"]["eps"]["type"], "number");
        // the elapsed time is not logged (logs do not depend on the machine)
        assert!(s["properties"].get("elapsed").is_none());
    }
}
