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
