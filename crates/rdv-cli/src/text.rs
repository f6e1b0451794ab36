//! The human texts the CLI prints: a solution's summary, a polish
//! report, a certificate.

#[cfg(feature = "certify")]
use crate::certify::Certificate;
#[cfg(feature = "certify")]
use crate::polish::{PolishReport, PolishStatus};
use crate::solve::Solution;
use rdv_core::constraints::CONSTRAINTS;

/// The human summary printed after a solve.
pub fn human_summary(sol: &Solution) -> String {
    use std::fmt::Write;
    let o = &sol.outcome;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "scenario        {} (k_aggr = {})",
        sol.scenario.name, sol.k_aggr
    );
    let _ = writeln!(s, "status          {} ({:?})", o.status.name(), o.status);
    let _ = writeln!(
        s,
        "iterations      {} ({} feasibility), {} barrier stages",
        o.iterations, o.feasibility_iterations, o.stages
    );
    let _ = writeln!(
        s,
        "solve time      {:.3} s ({} thread{})",
        sol.solve_time,
        sol.threads,
        if sol.threads == 1 { "" } else { "s" }
    );
    let _ = writeln!(
        s,
        "cost            {:.6} (barrier {:.3e}, decrement {:.2e})",
        o.cost, o.barrier, o.decrement
    );
    let _ = writeln!(
        s,
        "grid            {} knots, dt = {} s",
        sol.t.len(),
        sol.problem.dt
    );
    let _ = writeln!(
        s,
        "predicted T_r,d {:.3} s after t_m",
        sol.problem.descent.rendezvous_time
    );
    match sol.rendezvous {
        Some(r) => {
            let _ = writeln!(s, "rendezvous      {:.3} s after t_m", r.time);
            let _ = writeln!(
                s,
                "  errors        e_x {:.3} m, e_y {:.3} m, e_chi {:.3} deg, e_v {:.3} m/s",
                r.e_x,
                r.e_y,
                r.e_chi.to_degrees(),
                r.e_v
            );
        }
        None => {
            let _ = writeln!(s, "rendezvous      none within the horizon");
        }
    }
    s.push_str(&constraints_text(sol));
    #[cfg(feature = "certify")]
    {
        if let Some(p) = &sol.polish {
            s.push_str(&polish_text(p));
        }
        for c in [&sol.certificate, &sol.certificate_relaxed]
            .into_iter()
            .flatten()
        {
            s.push_str(&certificate_text(c));
        }
    }
    s
}

/// Which constraints were active (for how long) and which violated (how
/// badly, where).
fn constraints_text(sol: &Solution) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let dt = sol.problem.dt;
    let mut any_active = false;
    for (info, st) in CONSTRAINTS.iter().zip(sol.report.stats.iter()) {
        if st.active_knots > 0 {
            if !any_active {
                let _ = writeln!(s, "active constraints (within 0.1 % of range)");
                any_active = true;
            }
            let _ = writeln!(
                s,
                "  {:22} {:7.1} s",
                info.name,
                st.active_knots as f64 * dt
            );
        }
    }
    let mut any_violated = false;
    for (info, st) in CONSTRAINTS.iter().zip(sol.report.stats.iter()) {
        if st.violated_knots > 0 {
            if !any_violated {
                let _ = writeln!(s, "violated constraints");
                any_violated = true;
            }
            let _ = writeln!(
                s,
                "  {:22} worst {:.4} {} at t = {:.1} s, on {} knots in [{:.1}, {:.1}] s",
                info.name,
                st.worst_violation,
                info.unit,
                sol.problem.time(st.worst_knot),
                st.violated_knots,
                sol.problem.time(st.first_violated),
                sol.problem.time(st.last_violated)
            );
        }
    }
    if !any_violated {
        let _ = writeln!(s, "violated constraints: none");
    }
    s
}

#[cfg(feature = "certify")]
/// The human text of a polish report.
pub fn polish_text(p: &PolishReport) -> String {
    let status = match &p.status {
        PolishStatus::QpFailed(why) => format!("QP failed: {why}"),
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
