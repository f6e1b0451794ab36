//! Worker threads for the solver's per-knot work (feature `parallel`, which
//! needs `std`): a [`Pool`] runs [`Environment::for_each_knot`] on several
//! cores. The knots' linearisation and cost derivatives are independent of
//! one another and the solver sums over knots itself, in order, so a solve
//! gives the same result to the last bit on any number of threads. The
//! Riccati sweep and the projection are recursions in time and stay on the
//! calling thread, and so does the evaluation of a trajectory (cheaper per
//! knot than handing it over).
//!
//! [`Environment::for_each_knot`]: crate::pronto::Environment::for_each_knot
extern crate std;

use crate::pronto::{Environment, Knot, KnotWork};

/// Fewest knots a thread is given at a time: a knot's work is a few
/// microseconds, a hand-over about one.
const MIN_KNOTS_PER_TASK: usize = 64;

/// A pool of worker threads. As an [`Environment`] itself it has no clock
/// and no progress sink.
#[derive(Debug)]
pub struct Pool {
    /// The `threads - 1` workers; none for one thread.
    pool: Option<rayon::ThreadPool>,
    threads: usize,
}

/// The pool could not start its threads.
#[derive(Debug)]
pub struct PoolError(rayon::ThreadPoolBuildError);

impl core::fmt::Display for PoolError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "cannot start the solver's worker threads: {}", self.0)
    }
}

impl std::error::Error for PoolError {}

impl Pool {
    /// A pool for `threads` threads in all (0: one per available core): the
    /// calling thread and `threads - 1` workers.
    pub fn new(threads: usize) -> Result<Self, PoolError> {
        let threads = if threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            threads
        };
        if threads <= 1 {
            return Ok(Self {
                pool: None,
                threads: 1,
            });
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads - 1)
            .thread_name(|i| std::format!("rdv-worker-{i}"))
            .build()
            .map(|pool| Self {
                pool: Some(pool),
                threads,
            })
            .map_err(PoolError)
    }

    /// Number of threads the work is spread over, the calling one included.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Runs `work(k, &mut knots[k])` for every knot: the knots split into
    /// one contiguous block per thread, the last block (where the backward
    /// Riccati sweep starts, on the calling thread) on the calling thread,
    /// so that its data is in that core's cache.
    pub fn for_each_knot(&self, knots: &mut [Knot], work: &KnotWork<'_>) {
        let block = knots.len().div_ceil(self.threads).max(MIN_KNOTS_PER_TASK);
        let run = |offset: usize, chunk: &mut [Knot]| {
            for (i, kn) in chunk.iter_mut().enumerate() {
                work(offset + i, kn);
            }
        };
        let Some(pool) = self.pool.as_ref().filter(|_| block < knots.len()) else {
            run(0, knots);
            return;
        };
        pool.in_place_scope(|scope| {
            let mut rest = knots;
            let mut offset = 0;
            while rest.len() > block {
                let (head, tail) = rest.split_at_mut(block);
                let start = offset;
                scope.spawn(move |_| run(start, head));
                offset += block;
                rest = tail;
            }
            run(offset, rest);
        });
    }
}

impl Environment for Pool {
    fn for_each_knot(&mut self, knots: &mut [Knot], work: &KnotWork<'_>) {
        Pool::for_each_knot(self, knots, work);
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::vec;

    #[test]
    fn every_knot_once_with_its_index() {
        for threads in [1, 2, 3, 8] {
            let pool = Pool::new(threads).unwrap();
            for len in [0, 1, 63, 64, 65, 129, 1000] {
                let mut knots = vec![Knot::default(); len];
                let calls = AtomicUsize::new(0);
                pool.for_each_knot(&mut knots, &|k, kn| {
                    calls.fetch_add(1, Ordering::Relaxed);
                    kn.x[0] += k as f64 + 1.0;
                });
                assert_eq!(calls.load(Ordering::Relaxed), len);
                for (k, kn) in knots.iter().enumerate() {
                    assert_eq!(kn.x[0], k as f64 + 1.0, "{threads} threads, {len} knots");
                }
            }
        }
    }

    #[test]
    fn blocks_run_on_several_threads() {
        let pool = Pool::new(2).unwrap();
        let mut knots = vec![Knot::default(); 4 * MIN_KNOTS_PER_TASK];
        let caller = std::thread::current().id();
        let elsewhere = AtomicUsize::new(0);
        pool.for_each_knot(&mut knots, &|_, _| {
            if std::thread::current().id() != caller {
                elsewhere.fetch_add(1, Ordering::Relaxed);
            }
        });
        // the first block on the worker, the last on the calling thread
        assert_eq!(elsewhere.load(Ordering::Relaxed), 2 * MIN_KNOTS_PER_TASK);
    }

    #[test]
    fn one_thread_is_the_calling_thread() {
        let pool = Pool::new(1).unwrap();
        assert!(pool.pool.is_none());
        let mut knots = vec![Knot::default(); 4 * MIN_KNOTS_PER_TASK];
        let caller = std::thread::current().id();
        pool.for_each_knot(&mut knots, &|_, _| {
            assert_eq!(std::thread::current().id(), caller);
        });
    }

    #[test]
    fn zero_threads_means_one_per_core() {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        assert_eq!(Pool::new(0).unwrap().threads(), cores);
    }
}
