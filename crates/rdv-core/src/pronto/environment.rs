//! What the solver needs from its caller: a clock, a progress sink and,
//! optionally, worker threads ([`Environment`]).

use super::record::IterationRecord;
use super::workspace::Knot;

/// Work on one knot: `work(k, knot)` for knot index `k`.
pub type KnotWork<'a> = dyn Fn(usize, &mut Knot) + Sync + 'a;

/// One step of a backward sweep through the knots: `sweep(k, knot)` for knot
/// index `k`; `false` ends the sweep.
pub type KnotSweep<'a> = dyn FnMut(usize, &mut Knot) -> bool + 'a;

/// What the solver needs from its caller: a clock, a progress sink and,
/// optionally, worker threads.
pub trait Environment {
    /// Seconds since an arbitrary epoch, or `None` without a clock (then the
    /// wall-clock budget is not enforced).
    fn now(&mut self) -> Option<f64> {
        None
    }
    /// Called after each accepted iteration.
    fn iteration(&mut self, _record: &IterationRecord) {}
    /// Runs `work(k, &mut knots[k])` for every knot, in any order and on any
    /// threads: each call reads and writes its own knot only, so the result
    /// does not depend on how the calls are spread (the solver sums over
    /// knots itself, in order). Then, or already while later work runs,
    /// runs `sweep(k, &mut knots[k])` on the calling thread for `k` from
    /// the last knot down to the first, each after `work(k)` and
    /// `sweep(k + 1)`, until a sweep returns `false` (the remaining work may
    /// then be left undone). The default runs the work in order on the
    /// calling thread, then the sweep; see `rdv_core::parallel` (feature
    /// `parallel`) for a thread pool that runs the sweep behind the work.
    fn for_each_knot(
        &mut self,
        knots: &mut [Knot],
        work: &KnotWork<'_>,
        sweep: &mut KnotSweep<'_>,
    ) {
        for (k, kn) in knots.iter_mut().enumerate() {
            work(k, kn);
        }
        for (k, kn) in knots.iter_mut().enumerate().rev() {
            if !sweep(k, kn) {
                break;
            }
        }
    }
}

/// An environment with no clock and no progress output.
#[derive(Clone, Copy, Debug, Default)]
pub struct Silent;
impl Environment for Silent {}
