//! The run summary ([`Summary`]): one definition, serde-derived, whose field
//! names are the keys of `--summary-json` and of the log's `rdv.run`
//! metadata; the reader parses it back into the same type (keys documented
//! in docs/cli.md).

use crate::solve::Solution;
use rdv_core::constraints::CONSTRAINTS;
use rdv_core::pronto::record::serde_support::nullable;
use rdv_core::pronto::{Status, Workspace};
use serde::{Deserialize, Serialize};
#[cfg(feature = "certify")]
use serde_json::json;
use serde_json::Value;
use std::collections::BTreeMap;

/// Whether a status counts as converged.
pub fn converged(status: &Status) -> bool {
    matches!(status, Status::Converged)
}

/// Whether a summary carries the run's wall-clock fields: a log leaves
/// them out, so that identical runs give identical files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Timing {
    /// With `solve_time_s`, `threads` and the offline tools' `time_s`.
    Include,
    /// Without them.
    Exclude,
}

/// The errors at the rendezvous (model.md §7).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RendezvousErrors {
    /// `e_x` \[m\].
    #[serde(with = "nullable")]
    pub e_x_m: f64,
    /// `e_y` \[m\].
    #[serde(with = "nullable")]
    pub e_y_m: f64,
    /// `e_chi` \[deg\].
    #[serde(with = "nullable")]
    pub e_chi_deg: f64,
    /// `e_v` \[m/s\].
    #[serde(with = "nullable")]
    pub e_v_mps: f64,
}

/// One violated constraint: how badly, where, how often.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViolationEntry {
    /// Constraint name.
    pub constraint: String,
    /// Unit of `worst`.
    pub unit: String,
    /// Worst violation in that unit (`null` if not finite).
    pub worst: Option<f64>,
    /// Time of the worst violation \[s\].
    pub worst_time_s: f64,
    /// Knots where it is violated.
    pub knots: usize,
    /// First time it is violated \[s\].
    pub first_time_s: f64,
    /// Last time it is violated \[s\].
    pub last_time_s: f64,
}

/// The run summary of a solution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Aggressiveness index.
    pub kaggr: f64,
    /// Status name (`converged`, `iteration_limit`, ...).
    pub status: String,
    /// The status with its detail (where a failure happened).
    pub status_detail: String,
    /// Whether it converged.
    pub converged: bool,
    /// Newton iterations, both phases.
    pub iterations: usize,
    /// Of which in the feasibility phase.
    pub feasibility_iterations: usize,
    /// Barrier stages entered.
    pub stages: usize,
    /// Objective of model.md §6 (after a polish: the polished one).
    pub cost: Option<f64>,
    /// Barrier terms.
    pub barrier: Option<f64>,
    /// Last Newton decrement.
    pub newton_decrement: Option<f64>,
    /// Rendezvous time after `t_m` \[s\], if the UAV landed.
    pub rendezvous_time_s: Option<f64>,
    /// `T_r,d` of model.md §7 \[s\].
    pub predicted_rendezvous_time_s: f64,
    /// The errors at the rendezvous.
    pub errors_at_rendezvous: Option<RendezvousErrors>,
    /// Constraint name -> worst violation in its physical unit (0: satisfied).
    pub max_violation: BTreeMap<String, Option<f64>>,
    /// Constraint name -> fraction of its knots within 1e-3 (scaled) of the bound.
    pub active_fraction: BTreeMap<String, f64>,
    /// Every violated constraint.
    pub violations: Vec<ViolationEntry>,
    /// `max |x_{k+1} - F(x_k, u_k)|` of the trajectory (`null` when it
    /// has a non-finite number).
    pub dynamics_gap: Option<f64>,
    /// The time of the first knot with a non-finite state or input \[s\];
    /// absent when every number is finite. The rendezvous and the
    /// dynamics gap are then `null`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub non_finite_from_s: Option<f64>,
    /// Time step \[s\].
    pub dt_s: f64,
    /// Knots.
    pub knots: usize,
    /// The solver's workspace for this grid \[B\].
    pub workspace_bytes: usize,
    /// Time of the last knot \[s\].
    pub horizon_s: f64,
    /// Wall-clock solve time \[s\] (not in logs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solve_time_s: Option<f64>,
    /// Threads of the solver's per-knot work (not in logs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub threads: Option<usize>,
    /// PRONTO's own cost, after a polish.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pronto_cost: Option<Value>,
    /// The polish report.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polish: Option<Value>,
    /// The optimality certificate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub certificate: Option<Value>,
    /// The certificate against the problem with the forced bounds moved.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub certificate_relaxed: Option<Value>,
}

fn finite_or_null(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

impl Summary {
    /// The summary of a solution.
    pub fn of(sol: &Solution, timing: Timing) -> Self {
        let o = &sol.outcome;
        let mut max_violation = BTreeMap::new();
        let mut active_fraction = BTreeMap::new();
        let mut violations = Vec::new();
        let time = |k| sol.problem.time(k);
        for (info, st) in CONSTRAINTS.iter().zip(sol.report.stats.iter()) {
            let name = info.name.to_string();
            max_violation.insert(name.clone(), finite_or_null(st.worst_violation));
            let frac = if st.applicable_knots > 0 {
                st.active_knots as f64 / st.applicable_knots as f64
            } else {
                0.0
            };
            active_fraction.insert(name.clone(), frac);
            if st.violated_knots > 0 {
                violations.push(ViolationEntry {
                    constraint: name,
                    unit: info.unit.to_string(),
                    worst: finite_or_null(st.worst_violation),
                    worst_time_s: time(st.worst_knot),
                    knots: st.violated_knots,
                    first_time_s: time(st.first_violated),
                    last_time_s: time(st.last_violated),
                });
            }
        }
        let include = timing == Timing::Include;
        let s = Self {
            scenario: sol.scenario.name.clone(),
            kaggr: sol.k_aggr,
            status: o.status.name().to_string(),
            status_detail: format!("{:?}", o.status),
            converged: converged(&o.status),
            iterations: o.iterations,
            feasibility_iterations: o.feasibility_iterations,
            stages: o.stages,
            cost: finite_or_null(sol.cost()),
            barrier: finite_or_null(o.barrier),
            newton_decrement: finite_or_null(o.decrement),
            rendezvous_time_s: sol.rendezvous.map(|r| r.time),
            predicted_rendezvous_time_s: sol.problem.descent.rendezvous_time,
            errors_at_rendezvous: sol.rendezvous.map(|r| RendezvousErrors {
                e_x_m: r.e_x,
                e_y_m: r.e_y,
                e_chi_deg: r.e_chi.to_degrees(),
                e_v_mps: r.e_v,
            }),
            max_violation,
            active_fraction,
            violations,
            dynamics_gap: finite_or_null(sol.dynamics_gap),
            non_finite_from_s: sol.first_non_finite().map(time),
            dt_s: sol.problem.dt,
            knots: sol.t.len(),
            workspace_bytes: sol.t.len() * Workspace::bytes_per_knot(),
            horizon_s: sol.t.last().copied().unwrap_or(0.0),
            solve_time_s: include.then_some(sol.solve_time),
            threads: include.then_some(sol.threads),
            pronto_cost: None,
            polish: None,
            certificate: None,
            certificate_relaxed: None,
        };
        #[cfg(feature = "certify")]
        let s = summarise(sol, s, timing);
        s
    }

    /// The summary as a JSON value, its keys in order.
    pub fn to_value(&self) -> Value {
        serde_json::to_value(self).unwrap_or(Value::Null)
    }
}

/// The summary JSON of a solution (keys in order, as logged and written).
pub fn summary_json(sol: &Solution, timing: Timing) -> Value {
    Summary::of(sol, timing).to_value()
}

/// The offline tools' parts of a solution's summary.
#[cfg(feature = "certify")]
fn summarise(sol: &Solution, mut s: Summary, timing: Timing) -> Summary {
    if let Some(p) = &sol.polish {
        s.pronto_cost = Some(json!(sol
            .outcome
            .cost
            .is_finite()
            .then_some(sol.outcome.cost)));
        s.polish = Some(timed(json!(p), timing));
    }
    s.certificate = sol.certificate.as_ref().map(|c| timed(json!(c), timing));
    s.certificate_relaxed = sol
        .certificate_relaxed
        .as_ref()
        .map(|c| timed(json!(c), timing));
    s
}

/// `v` without its `time_s` fields when timing is excluded (byte-identical logs).
#[cfg(feature = "certify")]
fn timed(mut v: Value, timing: Timing) -> Value {
    fn strip(v: &mut Value) {
        match v {
            Value::Object(m) => {
                m.retain(|k, _| !k.ends_with("time_s"));
                m.values_mut().for_each(strip);
            }
            Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    if timing == Timing::Exclude {
        strip(&mut v);
    }
    v
}
