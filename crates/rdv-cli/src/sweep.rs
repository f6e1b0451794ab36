//! One row of `rdv sweep`'s comparison table ([`SweepRow`]), rendered as a
//! table line and as CSV.

use crate::solve::Solution;
use rdv_core::solution::{nan_max, Rendezvous};

/// A sweep's result at one aggressiveness index.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SweepRow {
    /// Aggressiveness index.
    pub kaggr: f64,
    /// Status name.
    pub status: &'static str,
    /// Newton iterations.
    pub iterations: usize,
    /// Objective of model.md §6.
    pub cost: f64,
    /// `T_r,d` of model.md §7 \[s\].
    pub predicted_rendezvous_time: f64,
    /// The rendezvous, if the UAV landed.
    pub rendezvous: Option<Rendezvous>,
    /// Worst scaled constraint value `max c_j` (> 0: violated).
    pub worst_violation: f64,
    /// Wall-clock solve time \[s\].
    pub solve_time: f64,
}

impl SweepRow {
    /// The CSV header.
    pub const CSV_HEADER: &'static str = "kaggr,status,iterations,cost,predicted_rendezvous_time_s,rendezvous_time_s,e_x_m,e_y_m,e_chi_deg,e_v_mps,worst_violation_scaled,solve_time_s";

    /// The row of a solution.
    pub fn of(sol: &Solution) -> Self {
        let worst = sol.report.stats.iter().map(|s| s.worst_scaled);
        Self {
            kaggr: sol.k_aggr,
            status: sol.outcome.status.name(),
            iterations: sol.outcome.iterations,
            cost: sol.outcome.cost,
            predicted_rendezvous_time: sol.problem.descent.rendezvous_time,
            rendezvous: sol.rendezvous,
            worst_violation: worst.fold(f64::NEG_INFINITY, nan_max),
            solve_time: sol.solve_time,
        }
    }

    /// The rendezvous time and errors (`e_chi` in degrees), if any.
    fn rendezvous_columns(&self) -> [Option<f64>; 5] {
        let r = self.rendezvous;
        [
            r.map(|r| r.time),
            r.map(|r| r.e_x),
            r.map(|r| r.e_y),
            r.map(|r| r.e_chi.to_degrees()),
            r.map(|r| r.e_v),
        ]
    }

    /// The row as a CSV line (no newline); no rendezvous leaves its columns empty.
    pub fn csv(&self) -> String {
        let [t, ex, ey, echi, ev] = self
            .rendezvous_columns()
            .map(|v| v.map(|v| format!("{v:.6}")).unwrap_or_default());
        format!(
            "{},{},{},{:.9},{:.6},{t},{ex},{ey},{echi},{ev},{:.3e},{:.3}",
            self.kaggr,
            self.status,
            self.iterations,
            self.cost,
            self.predicted_rendezvous_time,
            self.worst_violation,
            self.solve_time
        )
    }

    /// The table's header line.
    pub fn table_header() -> String {
        format!(
            "{:>6} {:>10} {:>6} {:>12} {:>10} {:>10} {:>8} {:>8} {:>9} {:>8} {:>9}",
            "k_aggr",
            "status",
            "iter",
            "cost",
            "T_r,d [s]",
            "T_r [s]",
            "e_x [m]",
            "e_y [m]",
            "e_chi[deg]",
            "e_v[m/s]",
            "time [s]"
        )
    }

    /// The row as a table line; no rendezvous shows `-`.
    pub fn table_row(&self) -> String {
        let [t, ex, ey, echi, ev] = self.rendezvous_columns();
        let g =
            |v: Option<f64>, p: usize| v.map(|v| format!("{v:.p$}")).unwrap_or_else(|| "-".into());
        format!(
            "{:>6} {:>10} {:>6} {:>12.5} {:>10.3} {:>10} {:>8} {:>8} {:>9} {:>8} {:>9.2}",
            self.kaggr,
            self.status,
            self.iterations,
            self.cost,
            self.predicted_rendezvous_time,
            g(t, 3),
            g(ex, 2),
            g(ey, 2),
            g(echi, 3),
            g(ev, 3),
            self.solve_time
        )
    }
}
