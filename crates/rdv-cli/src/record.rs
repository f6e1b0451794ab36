//! The per-knot record of a trajectory ([`StateRecord`]): one definition,
//! serde-derived, whose field names are the keys of the log's
//! `/rdv/state` messages. The MCAP writer and reader, the summary and the
//! Python module all use it, and [`Columns`] turns records into the arrays
//! Python sees.

use rdv_core::constraints::{quantities, scaled, CONSTRAINTS, NC};
use rdv_core::model::{NU, NX};
use rdv_core::problem::Problem;
use rdv_core::pronto::record::serde_support::nullable;
use serde::de::{Deserializer, Error as _, MapAccess, Visitor};
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};

/// Scaled constraint margins `-c_j` at a knot, in the order of
/// [`CONSTRAINTS`] (NaN where a constraint does not apply); logged as an
/// object keyed by constraint name, `null` for NaN.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Margins(pub [f64; NC]);

impl Default for Margins {
    fn default() -> Self {
        Self([f64::NAN; NC])
    }
}

impl Serialize for Margins {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(NC))?;
        for (c, v) in CONSTRAINTS.iter().zip(self.0.iter()) {
            m.serialize_entry(c.name, &v.is_finite().then_some(*v))?;
        }
        m.end()
    }
}

impl<'de> Deserialize<'de> for Margins {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Names;
        impl<'de> Visitor<'de> for Names {
            type Value = Margins;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(
                    f,
                    "an object with a margin (or null) for each of the {NC} constraints"
                )
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Margins, A::Error> {
                let mut out = [f64::NAN; NC];
                let mut seen = [false; NC];
                while let Some(name) = map.next_key::<String>()? {
                    let j = CONSTRAINTS
                        .iter()
                        .position(|c| c.name == name)
                        .ok_or_else(|| A::Error::custom(format!("unknown constraint `{name}`")))?;
                    let v: Option<f64> = map.next_value()?;
                    if let (Some(o), Some(s)) = (out.get_mut(j), seen.get_mut(j)) {
                        *o = v.unwrap_or(f64::NAN);
                        *s = true;
                    }
                }
                match seen.iter().position(|s| !s) {
                    Some(j) => Err(A::Error::custom(format!(
                        "no margin for `{}`",
                        CONSTRAINTS.get(j).map_or("?", |c| c.name)
                    ))),
                    None => Ok(Margins(out)),
                }
            }
        }
        d.deserialize_map(Names)
    }
}

/// One knot of a trajectory as logged: time, states and inputs by their
/// names (model.md §4), inertial positions (NED) and the derived
/// quantities the constraints bound.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateRecord {
    /// Time \[s\].
    #[serde(with = "nullable")]
    pub t: f64,
    /// Longitudinal error `e_x` \[m\].
    #[serde(with = "nullable")]
    pub e_x: f64,
    /// Lateral error `e_y` \[m\].
    #[serde(with = "nullable")]
    pub e_y: f64,
    /// Height error `e_z` \[m\] (down).
    #[serde(with = "nullable")]
    pub e_z: f64,
    /// Speed error `e_v` \[m/s\].
    #[serde(with = "nullable")]
    pub e_v: f64,
    /// Flight path angle `e_gamma` \[rad\].
    #[serde(with = "nullable")]
    pub e_gamma: f64,
    /// Course error `e_chi` \[rad\].
    #[serde(with = "nullable")]
    pub e_chi: f64,
    /// Roll `e_phi` \[rad\].
    #[serde(with = "nullable")]
    pub e_phi: f64,
    /// UGV speed `v_G` \[m/s\].
    #[serde(rename = "v_G", with = "nullable")]
    pub v_g: f64,
    /// UGV arc length `s_G` \[m\].
    #[serde(rename = "s_G", with = "nullable")]
    pub s_g: f64,
    /// Thrust `u1` \[N\].
    #[serde(with = "nullable")]
    pub u1: f64,
    /// Roll rate `u2` \[rad/s\].
    #[serde(with = "nullable")]
    pub u2: f64,
    /// Lift coefficient `u3` \[-\].
    #[serde(with = "nullable")]
    pub u3: f64,
    /// UGV acceleration `u4` \[m/s^2\].
    #[serde(with = "nullable")]
    pub u4: f64,
    /// UAV north \[m\].
    #[serde(with = "nullable")]
    pub uav_north: f64,
    /// UAV east \[m\].
    #[serde(with = "nullable")]
    pub uav_east: f64,
    /// UAV down \[m\].
    #[serde(with = "nullable")]
    pub uav_down: f64,
    /// UGV north \[m\].
    #[serde(with = "nullable")]
    pub ugv_north: f64,
    /// UGV east \[m\].
    #[serde(with = "nullable")]
    pub ugv_east: f64,
    /// Airspeed \[m/s\].
    #[serde(with = "nullable")]
    pub airspeed: f64,
    /// Load factor \[-\].
    #[serde(with = "nullable")]
    pub load_factor: f64,
    /// Crab angle `chi_A - psi_A` \[rad\].
    #[serde(with = "nullable")]
    pub crab_angle: f64,
    /// UAV heading `psi_A` \[rad\] (where the nose points).
    #[serde(with = "nullable")]
    pub uav_heading: f64,
    /// Scaled constraint margins.
    pub margins: Margins,
}

impl StateRecord {
    /// The record of knot `k` of `problem` at time `t` \[s\] with state `x`
    /// and input `u`.
    pub fn of(problem: &Problem, k: usize, t: f64, x: &[f64; NX], u: &[f64; NU]) -> Self {
        let p = problem;
        let (a, g) = p.model.to_inertial(x);
        let q = quantities(&p.model, &p.limits, x, u);
        let kind = p.kind(k);
        let c = scaled(&p.model, &p.limits, x, u);
        let margins = std::array::from_fn(|j| {
            let applies = CONSTRAINTS
                .get(j)
                .is_some_and(|info| kind.applies(info.involves_input));
            match c.get(j) {
                Some(cj) if applies => -cj,
                _ => f64::NAN,
            }
        });
        let [e_x, e_y, e_z, e_v, e_gamma, e_chi, e_phi, v_g, s_g] = *x;
        let [u1, u2, u3, u4] = *u;
        Self {
            t,
            e_x,
            e_y,
            e_z,
            e_v,
            e_gamma,
            e_chi,
            e_phi,
            v_g,
            s_g,
            u1,
            u2,
            u3,
            u4,
            uav_north: a.position[0],
            uav_east: a.position[1],
            uav_down: a.position[2],
            ugv_north: g.position[0],
            ugv_east: g.position[1],
            airspeed: q.airspeed,
            load_factor: q.load_factor,
            crab_angle: q.crab,
            uav_heading: a.course - q.crab,
            margins: Margins(margins),
        }
    }

    /// The state, in the order of model.md §4.
    pub fn x(&self) -> [f64; NX] {
        let r = self;
        [
            r.e_x, r.e_y, r.e_z, r.e_v, r.e_gamma, r.e_chi, r.e_phi, r.v_g, r.s_g,
        ]
    }

    /// The input, in the order of model.md §4.
    pub fn u(&self) -> [f64; NU] {
        [self.u1, self.u2, self.u3, self.u4]
    }

    /// UAV position (north, east, down) \[m\].
    pub fn uav_position(&self) -> [f64; 3] {
        [self.uav_north, self.uav_east, self.uav_down]
    }

    /// UGV position (north, east, down = 0) \[m\].
    pub fn ugv_position(&self) -> [f64; 3] {
        [self.ugv_north, self.ugv_east, 0.0]
    }
}

/// Records as arrays (row-major, float64): what the Python module hands
/// to numpy, for a solution and for a log alike.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Columns {
    /// Number of knots.
    pub len: usize,
    /// Times \[s\], `len`.
    pub t: Vec<f64>,
    /// States, `len x 9`.
    pub x: Vec<f64>,
    /// Inputs, `len x 4`.
    pub u: Vec<f64>,
    /// UAV positions (NED) \[m\], `len x 3`.
    pub uav_position: Vec<f64>,
    /// UGV positions (NED) \[m\], `len x 3`.
    pub ugv_position: Vec<f64>,
    /// Airspeed \[m/s\], `len`.
    pub airspeed: Vec<f64>,
    /// Load factor, `len`.
    pub load_factor: Vec<f64>,
    /// Crab angle \[rad\], `len`.
    pub crab_angle: Vec<f64>,
    /// Each constraint's name and margins, `len`.
    pub margins: Vec<(&'static str, Vec<f64>)>,
}

impl Columns {
    /// The columns of `records`.
    pub fn of(records: &[StateRecord]) -> Self {
        let flat = |f: &dyn Fn(&StateRecord) -> Vec<f64>| records.iter().flat_map(f).collect();
        let col = |f: &dyn Fn(&StateRecord) -> f64| records.iter().map(f).collect();
        Self {
            len: records.len(),
            t: col(&|r| r.t),
            x: flat(&|r| r.x().to_vec()),
            u: flat(&|r| r.u().to_vec()),
            uav_position: flat(&|r| r.uav_position().to_vec()),
            ugv_position: flat(&|r| r.ugv_position().to_vec()),
            airspeed: col(&|r| r.airspeed),
            load_factor: col(&|r| r.load_factor),
            crab_angle: col(&|r| r.crab_angle),
            margins: CONSTRAINTS
                .iter()
                .enumerate()
                .map(|(j, c)| {
                    let m = records.iter().map(|r| r.margins.0.get(j).copied());
                    (c.name, m.map(|v| v.unwrap_or(f64::NAN)).collect())
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rdv_core::model::{input, state};

    /// The record's keys are the core's state and input names, so the log,
    /// the reader and Python agree with model.md §4's order.
    #[test]
    fn record_keys_are_the_model_names() {
        let v = serde_json::to_value(StateRecord::default()).unwrap_or_default();
        let keys: Vec<&str> = v
            .as_object()
            .map_or(vec![], |m| m.keys().map(String::as_str).collect());
        for name in state::NAMES.iter().chain(input::NAMES.iter()) {
            assert!(keys.contains(name), "{name} not in {keys:?}");
        }
        let r = StateRecord {
            e_x: 1.0,
            s_g: 9.0,
            u4: 13.0,
            ..StateRecord::default()
        };
        let back: StateRecord =
            serde_json::from_value(serde_json::to_value(r).unwrap_or_default()).unwrap_or_default();
        assert_eq!(back.x()[state::EX], 1.0);
        assert_eq!(back.x()[state::SG], 9.0);
        assert_eq!(back.u()[input::ACCEL], 13.0);
        assert!(back.t == 0.0 && back.margins.0.iter().all(|m| m.is_nan()));
    }

    /// Margins refuse unknown and missing constraints.
    #[test]
    fn margins_name_every_constraint() {
        let good = serde_json::to_value(Margins([0.5; NC])).unwrap_or_default();
        assert_eq!(
            serde_json::from_value::<Margins>(good.clone()).ok(),
            Some(Margins([0.5; NC]))
        );
        let mut extra = good.clone();
        if let Some(m) = extra.as_object_mut() {
            m.insert("warp_drive".into(), serde_json::json!(1.0));
        }
        let e = serde_json::from_value::<Margins>(extra)
            .err()
            .map(|e| e.to_string());
        assert!(e.is_some_and(|e| e.contains("unknown constraint `warp_drive`")));
        let mut short = good;
        if let Some(m) = short.as_object_mut() {
            m.remove("ground");
        }
        let e = serde_json::from_value::<Margins>(short)
            .err()
            .map(|e| e.to_string());
        assert!(e.is_some_and(|e| e.contains("no margin for `ground`")));
    }
}
