//! The human texts the CLI prints: a solution's summary (from its
//! [`Summary`], the same for a run and for a log), a polish report, a
//! certificate, a simulated flight.

#[cfg(feature = "certify")]
use crate::certify::Certificate;
#[cfg(feature = "certify")]
use crate::polish::{PolishReport, PolishStatus};
use crate::solve::Solution;
use crate::summary::Summary;
use rdv_core::constraints::CONSTRAINTS;

/// How much a summary text says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Detail {
    /// In the user's words: what was solved, whether it worked, when the
    /// vehicles meet, what limited the trajectory.
    Plain,
    /// Plus the solver's own terms (status detail, stages, barrier,
    /// Newton decrement, dynamics gap, grid, workspace).
    Verbose,
}

/// `n` and the noun, singular or plural (`1 iteration`, `9 iterations`).
pub fn count(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// A constraint's name in plain words (model.md §5).
pub fn plain_name(constraint: &str) -> &str {
    match constraint {
        "airspeed_min" => "minimum airspeed",
        "airspeed_max" => "maximum airspeed",
        "load_factor_min" => "minimum load factor",
        "load_factor_max" => "maximum load factor",
        "flight_path_min" => "steepest descent",
        "flight_path_max" => "steepest climb",
        "thrust_min" => "zero thrust",
        "thrust_max" => "maximum thrust",
        "roll_min" => "bank limit (left)",
        "roll_max" => "bank limit (right)",
        "roll_rate_min" => "roll-rate limit (left)",
        "roll_rate_max" => "roll-rate limit (right)",
        "lift_coefficient_min" => "minimum lift coefficient",
        "lift_coefficient_max" => "maximum lift coefficient",
        "friction_circle" => "UGV tyre grip (friction circle)",
        "ground" => "ground clearance",
        "docking_alignment" => "docking alignment",
        other => other,
    }
}

/// A violation in the unit a person reads (degrees for angles).
fn in_display_unit(value: f64, unit: &str) -> (f64, String) {
    match unit {
        "rad" => (value.to_degrees(), "deg".to_string()),
        "rad/s" => (value.to_degrees(), "deg/s".to_string()),
        "-" => (value, String::new()),
        u => (value, u.to_string()),
    }
}

/// What the solver did, in words: converged or why not, in how many
/// iterations and (when timed) how long.
fn result_line(s: &Summary) -> String {
    let its = count(s.iterations, "iteration");
    let timing = match (s.solve_time_s, s.threads) {
        (Some(t), Some(n)) => format!(" ({t:.2} s on {})", count(n, "thread")),
        _ => String::new(),
    };
    match s.status.as_str() {
        "converged" if s.violations.is_empty() => format!("converged in {its}{timing}"),
        "converged" => format!(
            "converged in {its}{timing}, with {} violated only as far as the initial state forces (below)",
            count(s.violations.len(), "constraint")
        ),
        "infeasible" => format!(
            "not converged to a feasible trajectory: after {its}{timing} {} remain violated beyond what the initial state forces; the trajectory is the least violation found (below)",
            count(s.violations.len(), "constraint")
        ),
        "iteration_limit" => format!(
            "not converged: the iteration budget ran out after {its}{timing}; the trajectory is the last iterate"
        ),
        "time_limit" => format!(
            "not converged: the time budget ran out after {its}{timing}; the trajectory is the last iterate"
        ),
        "stalled" => format!(
            "not converged: no further improvement after {its}{timing} (the line search stalled)"
        ),
        "numerical_failure" => format!(
            "failed after {its}{timing}: a number overflowed or a factorisation failed ({})",
            s.status_detail
        ),
        other => format!("{other} after {its}{timing} ({})", s.status_detail),
    }
}

/// Which constraints were met, which held the trajectory at a limit (for
/// how long) and which were violated (how badly, where).
fn limits_lines(s: &Summary) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let horizon = (s.knots.saturating_sub(1)) as f64 * s.dt_s;
    let at_limit: Vec<String> = CONSTRAINTS
        .iter()
        .filter_map(|c| {
            let f = s.active_fraction.get(c.name).copied().unwrap_or(0.0);
            (f > 0.0).then(|| format!("{} for {:.1} s", plain_name(c.name), f * horizon))
        })
        .collect();
    let held = if at_limit.is_empty() {
        "none at a limit".to_string()
    } else {
        format!("at a limit: {}", at_limit.join(", "))
    };
    if s.violations.is_empty() {
        let _ = writeln!(out, "limits     every constraint met; {held}");
        return out;
    }
    let _ = writeln!(
        out,
        "limits     {} violated; {held}",
        count(s.violations.len(), "constraint")
    );
    for v in &s.violations {
        let worst = match v.worst {
            Some(w) => {
                let (w, unit) = in_display_unit(w, &v.unit);
                format!("by {w:.4} {unit}").trim_end().to_string()
            }
            None => "by a non-finite amount".to_string(),
        };
        let _ = writeln!(
            out,
            "           {} {worst} at t = {:.1} s, on {} in [{:.1}, {:.1}] s",
            plain_name(&v.constraint),
            v.worst_time_s,
            count(v.knots, "knot"),
            v.first_time_s,
            v.last_time_s
        );
    }
    out
}

/// The human summary of a solve, from its [`Summary`] (so a log's stored
/// summary reads the same as the run's).
pub fn summary_text(s: &Summary, detail: Detail) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "result     {} scenario, k_aggr = {} (0 gentle, 1 aggressive): {}",
        s.scenario,
        s.kaggr,
        result_line(s)
    );
    match (s.rendezvous_time_s, &s.errors_at_rendezvous) {
        (Some(t), Some(e)) => {
            let _ = writeln!(
                out,
                "meeting    the UAV lands on the UGV {t:.1} s after the manoeuvre starts (the descent was planned to take {:.1} s)",
                s.predicted_rendezvous_time_s
            );
            let _ = writeln!(
                out,
                "touchdown  UAV minus the UGV's dock: along-track {:.2} m, cross-track {:.2} m, course {:.2} deg, speed {:.2} m/s",
                e.e_x_m, e.e_y_m, e.e_chi_deg, e.e_v_mps
            );
        }
        _ => match s.non_finite_from_s {
            Some(t) => {
                let _ = writeln!(
                    out,
                    "meeting    not computed: the trajectory has non-finite numbers from t = {t:.1} s"
                );
            }
            None => {
                let _ = writeln!(
                    out,
                    "meeting    none: the UAV does not reach the UGV within the {:.1} s horizon",
                    s.horizon_s
                );
            }
        },
    }
    out.push_str(&limits_lines(s));
    match s.cost {
        Some(c) => {
            let _ = writeln!(
                out,
                "cost       {c:.6} (model.md §6: tracking and effort; lower is better)"
            );
        }
        None => {
            let _ = writeln!(out, "cost       not finite");
        }
    }
    if detail == Detail::Verbose {
        out.push_str(&solver_lines(s));
    }
    out
}

/// The solver's own terms (`--verbose`).
fn solver_lines(s: &Summary) -> String {
    let g = |v: Option<f64>| v.map_or("null".to_string(), |v| format!("{v:.3e}"));
    format!(
        "solver     status {} ({}); {} ({} in the feasibility phase), {}\n           barrier {}, Newton decrement {}, dynamics gap {}\n           T_r,d {:.3} s; grid {} knots, dt = {} s, horizon {:.1} s; workspace {} B\n",
        s.status,
        s.status_detail,
        count(s.iterations, "Newton iteration"),
        s.feasibility_iterations,
        count(s.stages, "barrier stage"),
        g(s.barrier),
        g(s.newton_decrement),
        g(s.dynamics_gap),
        s.predicted_rendezvous_time_s,
        s.knots,
        s.dt_s,
        s.horizon_s,
        s.workspace_bytes
    )
}

/// The polish and certificate texts of a solution, if it has them.
#[cfg(feature = "certify")]
pub fn offline_text(sol: &Solution) -> String {
    let mut s = String::new();
    if let Some(p) = &sol.polish {
        s.push_str(&polish_text(p));
    }
    for c in [&sol.certificate, &sol.certificate_relaxed]
        .into_iter()
        .flatten()
    {
        s.push_str(&certificate_text(c));
    }
    s
}

/// The polish and certificate texts (none in a build without them).
#[cfg(not(feature = "certify"))]
pub fn offline_text(_sol: &Solution) -> String {
    String::new()
}

#[cfg(feature = "certify")]
/// The human text of a polish report.
pub fn polish_text(p: &PolishReport) -> String {
    let status = match &p.status {
        PolishStatus::QpFailed(why) => format!("QP failed: {why}"),
        PolishStatus::TimeLimit => "time_limit: stopped, its time budget ran out".to_string(),
        other => other.name().to_string(),
    };
    let tr = |v: Option<f64>| {
        v.map(|t| format!("{t:.3} s"))
            .unwrap_or_else(|| "none".into())
    };
    let moved: Vec<String> = p
        .moved_bounds
        .iter()
        .map(|m| {
            format!(
                "{} in [{:.2}, {:.2}] s",
                m.constraint, m.first_time_s, m.last_time_s
            )
        })
        .collect();
    let moved = if moved.is_empty() {
        String::new()
    } else {
        format!(
            "  bounds moved  where the initial state forces a violation: {}\n",
            moved.join(", ")
        )
    };
    moved
        + &format!(
        "polish          {status}, {} SQP iterations, {:.2} s\n  cost          {:.9} -> {:.9} ({:+.4} %)\n  rendezvous    {} -> {}\n",
        p.iterations.len(),
        p.time_s,
        p.cost_before,
        p.cost_after,
        100.0 * p.cost_change,
        tr(p.rendezvous_before_s),
        tr(p.rendezvous_after_s)
    )
}

#[cfg(feature = "certify")]
/// The human text of a certificate.
pub fn certificate_text(c: &Certificate) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "certificate     {} ({:.2} s)",
        c.verdict.describe(),
        c.time_s
    );
    let _ = writeln!(
        s,
        "  feasibility   dynamics gap {:.2e}, {} constraints violated",
        c.dynamics_gap,
        c.violations.len()
    );
    if let Some(st) = &c.stationarity {
        let _ = writeln!(
            s,
            "  stationarity  residual {:.2e} ({:.2e} relative, largest at {}), {} active ({} strongly), complementarity {:.1e}",
            st.residual, st.relative, st.worst_variable, st.active, st.strongly_active, st.complementarity
        );
    }
    if let Some(so) = &c.second_order {
        match &so.inertia {
            Some(i) => {
                let _ = writeln!(
                    s,
                    "  second order  KKT inertia ({}, {}, {}), expected ({}, {}, 0), delta {:.0e}: {}",
                    i.positive,
                    i.negative,
                    i.zero,
                    so.expected.positive,
                    so.expected.negative,
                    so.delta,
                    if so.passed { "reduced Hessian positive definite" } else { "failed" }
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "  second order  not made: {}",
                    so.detail.as_deref().unwrap_or("-")
                );
            }
        }
    }
    for r in &c.reasons {
        let _ = writeln!(s, "  - {r}");
    }
    s
}

/// The human text of a simulated flight.
pub fn simulation_text(sim: &crate::sim::Simulation) -> String {
    use crate::sim::config::ReplanKind;
    use std::fmt::Write;
    let sm = crate::sim::summary::SimSummary::of(sim, crate::summary::Timing::Include);
    let sec = &sim.section;
    let mut s = String::new();
    let turbulence = match sec.w20_m_s {
        Some(w) => format!("turbulence W20 {w:.1} m/s"),
        None => format!(
            "{} turbulence (W20 {:.1} m/s)",
            sec.turbulence.name(),
            sec.turbulence.w20()
        ),
    };
    let _ = writeln!(
        s,
        "scenario        {} (k_aggr = {}), {turbulence}, seed {}",
        sm.scenario, sm.kaggr, sec.seed
    );
    let _ = writeln!(
        s,
        "outcome         {}{}",
        sm.outcome,
        if sm.reason.is_empty() {
            String::new()
        } else {
            format!(": {}", sm.reason)
        }
    );
    match &sm.touchdown {
        Some(t) => {
            let tol = &sim.touchdown;
            let _ = writeln!(
                s,
                "touchdown       {:.2} s after the manoeuvre began: e_x {:.3} m, e_y {:.3} m, e_chi {:.2} deg, e_v {:.3} m/s, sink {:.2} m/s (tolerances {} m, {} m, {} deg, {} m/s, {} m/s)",
                t.time_s, t.e_x_m, t.e_y_m, t.e_chi_deg, t.e_v_mps, t.sink_rate_mps, tol.e_x_m, tol.e_y_m, tol.e_chi_deg, tol.e_v_m_s, tol.sink_rate_m_s
            );
        }
        None => {
            let _ = writeln!(s, "touchdown       none");
        }
    }
    if let Some(t) = sm.go_around_time_s {
        let _ = writeln!(s, "go-around       began at {t:.2} s");
    }
    let r = &sm.replans;
    let ob = &sim.onboard;
    let how = match ob.replan {
        ReplanKind::RealTime => format!(
            "real-time, {} step{}",
            ob.replan_steps,
            if ob.replan_steps == 1 { "" } else { "s" }
        ),
        ReplanKind::Full => "full solves".to_string(),
        ReplanKind::Off => "off".to_string(),
    };
    let times = r.solve_time_s.map_or(String::new(), |t| {
        format!(
            "; solve time median {:.1} ms, 99th percentile {:.1} ms, max {:.1} ms",
            1e3 * t.median,
            1e3 * t.p99,
            1e3 * t.max
        )
    });
    let _ = writeln!(
        s,
        "replans         {} ({how}, every {} s): {} used, {} failed, {} missed the deadline{times}",
        r.count, ob.replan_period_s, r.used, r.failures, r.deadline_misses
    );
    let worst: Vec<String> = CONSTRAINTS
        .iter()
        .filter_map(|c| {
            let v = sm.worst_violation.get(c.name).copied().unwrap_or(0.0);
            let t = sm.worst_violation_time_s.get(c.name)?;
            (v > 0.0).then(|| format!("{} by {:.3} {} at {:.1} s", c.name, v, c.unit, t))
        })
        .collect();
    let _ = writeln!(
        s,
        "in flight       {}",
        if worst.is_empty() {
            "no constraint violated".to_string()
        } else {
            format!("violated: {}", worst.join(", "))
        }
    );
    s
}
