//! A simulated flight's summary ([`SimSummary`]): one definition, serde, the
//! keys of `rdv simulate --summary-json` and of the log's `rdv.simulate`
//! metadata. It holds every setting the flight was made with, so that a
//! run can be reproduced from its summary.

use super::config::{OnboardSection, SimulationSection, TouchdownSection};
use super::Simulation;
use crate::summary::Timing;
use rdv_core::constraints::CONSTRAINTS;
use rdv_core::pronto::record::serde_support::nullable;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The touchdown's state, in the summary's units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TouchdownEntry {
    /// Time after `t_m` \[s\].
    pub time_s: f64,
    /// `e_x` \[m\].
    pub e_x_m: f64,
    /// `e_y` \[m\].
    pub e_y_m: f64,
    /// `e_chi` \[deg\].
    pub e_chi_deg: f64,
    /// `e_v` \[m/s\].
    pub e_v_mps: f64,
    /// Sink rate \[m/s\].
    pub sink_rate_mps: f64,
    /// The UAV's speed relative to the UGV \[m/s\].
    pub relative_speed_mps: f64,
}

/// Percentiles of the replans' wall-clock times \[s\] (`null` without replans).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Times {
    /// Median.
    #[serde(with = "nullable")]
    pub median: f64,
    /// 99th percentile.
    #[serde(with = "nullable")]
    pub p99: f64,
    /// Largest.
    #[serde(with = "nullable")]
    pub max: f64,
}

/// The replans' counts and times.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReplanSummary {
    /// Replans made.
    pub count: usize,
    /// Whose plan took over.
    pub used: usize,
    /// Without a usable plan.
    pub failures: usize,
    /// That missed their deadline.
    pub deadline_misses: usize,
    /// Status name -> how many.
    pub statuses: BTreeMap<String, usize>,
    /// Wall-clock times (not in logs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solve_time_s: Option<Times>,
}

/// The first plan's solve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FirstPlan {
    /// Status name.
    pub status: String,
    /// Newton iterations.
    pub iterations: usize,
    /// Its cost (model.md §6).
    pub cost: Option<f64>,
    /// Its predicted rendezvous time after `t_m` \[s\].
    pub rendezvous_time_s: Option<f64>,
}

/// The summary of a simulated flight.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimSummary {
    /// Scenario name.
    pub scenario: String,
    /// Aggressiveness index.
    pub kaggr: f64,
    /// `landed`, `missed` or `aborted`.
    pub outcome: String,
    /// Why (empty when landed).
    pub reason: String,
    /// The touchdown, if the UAV touched down after `t_m`.
    pub touchdown: Option<TouchdownEntry>,
    /// When a go-around began \[s\], if one did.
    pub go_around_time_s: Option<f64>,
    /// The first plan.
    pub first_plan: FirstPlan,
    /// Constraint name -> the worst true violation in flight, physical
    /// units (0: never violated).
    pub worst_violation: BTreeMap<String, f64>,
    /// Constraint name -> when it was worst \[s\] (violated ones only).
    pub worst_violation_time_s: BTreeMap<String, f64>,
    /// The replans.
    pub replans: ReplanSummary,
    /// Simulated time \[s\].
    pub duration_s: f64,
    /// The `[simulation]` section in effect: every disturbance setting and the seed.
    pub simulation: SimulationSection,
    /// The `[onboard]` section in effect.
    pub onboard: OnboardSection,
    /// The `[touchdown]` tolerances in effect.
    pub tolerances: TouchdownSection,
    /// Wall-clock time of the whole run \[s\] (not in logs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_time_s: Option<f64>,
}

/// The value at fraction `q` of `sorted` (nearest rank).
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
    sorted.get(i).copied().unwrap_or(f64::NAN)
}

impl SimSummary {
    /// The summary of a simulation.
    pub fn of(sim: &Simulation, timing: Timing) -> Self {
        let f = &sim.flight;
        let touchdown = f.touchdown.map(|t| TouchdownEntry {
            time_s: t.time,
            e_x_m: t.e_x,
            e_y_m: t.e_y,
            e_chi_deg: t.e_chi.to_degrees(),
            e_v_mps: t.e_v,
            sink_rate_mps: t.sink_rate,
            relative_speed_mps: t.relative_speed,
        });
        let mut worst = BTreeMap::new();
        let mut worst_t = BTreeMap::new();
        for (c, (v, t)) in CONSTRAINTS.iter().zip(f.worst_violation.iter()) {
            worst.insert(c.name.to_string(), *v);
            if *v > 0.0 {
                worst_t.insert(c.name.to_string(), *t);
            }
        }
        let mut statuses = BTreeMap::new();
        let mut times: Vec<f64> = Vec::new();
        for r in &f.replans {
            *statuses
                .entry(r.report.outcome.status.name().to_string())
                .or_insert(0) += 1;
            times.push(r.report.solve_time);
        }
        times.sort_by(f64::total_cmp);
        let include = timing == Timing::Include;
        Self {
            scenario: sim.scenario.name.clone(),
            kaggr: sim.k_aggr,
            outcome: f.outcome.name().to_string(),
            reason: f.outcome.reason(),
            touchdown,
            go_around_time_s: f.samples.iter().find(|s| !s.tracking).map(|s| s.t),
            first_plan: FirstPlan {
                status: f.first_plan.status.name().to_string(),
                iterations: f.first_plan.iterations,
                cost: f.first_plan.cost.is_finite().then_some(f.first_plan.cost),
                rendezvous_time_s: f.first_rendezvous_time,
            },
            worst_violation: worst,
            worst_violation_time_s: worst_t,
            replans: ReplanSummary {
                count: f.stats.replans,
                used: f.stats.used,
                failures: f.stats.failures,
                deadline_misses: f.stats.deadline_misses,
                statuses,
                solve_time_s: include.then(|| Times {
                    median: percentile(&times, 0.5),
                    p99: percentile(&times, 0.99),
                    max: times.last().copied().unwrap_or(f64::NAN),
                }),
            },
            duration_s: f.samples.last().map_or(0.0, |s| s.t),
            simulation: sim.section.clone(),
            onboard: sim.onboard.clone(),
            tolerances: sim.touchdown.clone(),
            wall_time_s: include.then_some(sim.wall_time),
        }
    }

    /// The summary as a JSON value, its keys in order.
    pub fn to_value(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }
}
