//! The `--max-time` budget of one command: the solve, the polish, the
//! certificate and the writing of the log share it (docs/cli.md).
//!
//! The log is written last and cannot be cut short, so its predicted
//! writing time is kept back from the start: the solver is given the
//! budget less that time, and the polish and the certificate what is left
//! of the budget less that time.

use std::time::Instant;

/// The predicted time to write one knot of a solve log \[s\]: its three
/// messages serialised, compressed and written to the file. Twice the
/// rate measured in docs/cli.md, as a margin for slower machines.
pub const LOG_WRITE_S_PER_KNOT: f64 = 30e-6;

/// The least time the solver is given \[s\]; its first iteration always
/// runs, whatever the limit.
pub const LEAST_SOLVE_S: f64 = 1e-3;

/// A command's wall-clock budget, from its start.
#[derive(Clone, Copy, Debug)]
pub struct Budget {
    start: Instant,
    total: Option<f64>,
}

impl Budget {
    /// A budget of `total` seconds from now; `None`: no budget.
    pub fn start(total: Option<f64>) -> Self {
        Self {
            start: Instant::now(),
            total,
        }
    }

    /// The whole budget \[s\], if there is one.
    pub fn total(&self) -> Option<f64> {
        self.total
    }

    /// The predicted time to write the log of a trajectory of `knots`
    /// knots \[s\].
    pub fn log_write_time(knots: usize) -> f64 {
        LOG_WRITE_S_PER_KNOT * knots as f64
    }

    /// The solver's time limit for a problem of `knots` knots \[s\]: the
    /// budget less the log's predicted writing time, at least
    /// [`LEAST_SOLVE_S`]; `None` without a budget. It does not subtract
    /// the time already spent, so that the limit (which the log records
    /// with the settings) is the same number on every run.
    pub fn solver_limit(&self, knots: usize) -> Option<f64> {
        self.total
            .map(|t| (t - Self::log_write_time(knots)).max(LEAST_SOLVE_S))
    }

    /// The time left before the log of `knots` knots must be written
    /// \[s\]: infinite without a budget, negative once it is spent.
    pub fn left_before_log(&self, knots: usize) -> f64 {
        self.total.map_or(f64::INFINITY, |t| {
            t - self.start.elapsed().as_secs_f64() - Self::log_write_time(knots)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The solver gets the budget less the log's share, never less than
    /// the least time, and nothing changes without a budget.
    #[test]
    fn the_log_is_kept_its_share_of_the_budget() {
        let b = Budget::start(Some(2.0));
        let knots = 50_000;
        let share = Budget::log_write_time(knots);
        assert_eq!(b.solver_limit(knots), Some(2.0 - share));
        assert!(b.left_before_log(knots) <= 2.0 - share);
        assert_eq!(b.solver_limit(1_000_000_000), Some(LEAST_SOLVE_S));
        assert!(b.left_before_log(1_000_000_000) < 0.0);
        let none = Budget::start(None);
        assert_eq!(none.solver_limit(knots), None);
        assert_eq!(none.left_before_log(knots), f64::INFINITY);
    }
}
