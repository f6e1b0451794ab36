//! Worker threads for the solver's per-knot work (feature `parallel`, which
//! needs `std`): a [`Pool`] runs [`Environment::for_each_knot`] on several
//! cores. The knots' linearisation and cost derivatives are independent of
//! one another and the solver sums over knots itself, in order, so a solve
//! gives the same result to the last bit on any number of threads. The
//! Riccati sweeps are recursions in time: they run on the calling thread,
//! each knot's step as soon as that knot's work is done, while the workers
//! go on with the knots before it. The projection and the evaluation of a
//! trajectory stay on the calling thread (a knot's evaluation is cheaper
//! than handing it over).
//!
//! [`Environment::for_each_knot`]: crate::pronto::Environment::for_each_knot
extern crate std;

use crate::pronto::{Environment, Knot, KnotSweep, KnotWork, Silent};
use core::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Mutex};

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

/// A thread count as asked for: `threads`, or with 0 one per available core.
pub fn resolve_threads(threads: usize) -> usize {
    if threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        threads
    }
}

impl Pool {
    /// A pool for `threads` threads in all (0: one per available core): the
    /// calling thread and `threads - 1` workers.
    pub fn new(threads: usize) -> Result<Self, PoolError> {
        let threads = resolve_threads(threads);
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

    /// [`Environment::for_each_knot`] with the sweep behind the work: the
    /// knots split into chunks of 32 from the last one down, which every
    /// thread takes in that order as it is free; the calling thread sweeps
    /// each chunk as soon as it is done, and takes a chunk of work itself
    /// whenever the next one to sweep is still being worked on elsewhere. A
    /// chunk moves between threads whole (the queue hands it out, a channel
    /// brings it back), so every knot has one owner at a time.
    pub fn for_each_knot(
        &self,
        knots: &mut [Knot],
        work: &KnotWork<'_>,
        sweep: &mut KnotSweep<'_>,
    ) {
        let len = knots.len();
        let Some(pool) = self.pool.as_ref().filter(|_| len > SWEEP_CHUNK) else {
            Silent.for_each_knot(knots, work, sweep);
            return;
        };
        let chunks = len.div_ceil(SWEEP_CHUNK);
        // chunk c: knots [len - (c + 1) C, len - c C), the first one shorter
        let queue = Mutex::new(knots.rchunks_mut(SWEEP_CHUNK).enumerate());
        let stop = AtomicBool::new(false);
        let take = || {
            if stop.load(Ordering::Relaxed) {
                return None;
            }
            let (c, chunk) = queue.lock().unwrap_or_else(|e| e.into_inner()).next()?;
            let start = len - c * SWEEP_CHUNK - chunk.len();
            for (i, kn) in chunk.iter_mut().enumerate() {
                work(start + i, kn);
            }
            Some((c, chunk))
        };
        let (done, back) = mpsc::channel();
        let mut ready: std::vec::Vec<Option<&mut [Knot]>> = (0..chunks).map(|_| None).collect();
        pool.in_place_scope(|scope| {
            for _ in 1..self.threads {
                let done = done.clone();
                let take = &take;
                scope.spawn(move |_| {
                    while let Some(item) = take() {
                        if done.send(item).is_err() {
                            break;
                        }
                    }
                });
            }
            // the workers hold the only senders: if they all ended without
            // handing a chunk back, the sweep ends instead of waiting
            drop(done);
            'sweep: for c in 0..chunks {
                let chunk = loop {
                    if let Some(chunk) = ready.get_mut(c).and_then(Option::take) {
                        break chunk;
                    }
                    let arrived = match back.try_recv() {
                        Ok(item) => Some(item),
                        Err(_) => take().or_else(|| back.recv().ok()),
                    };
                    let Some((i, chunk)) = arrived else {
                        break 'sweep;
                    };
                    if let Some(slot) = ready.get_mut(i) {
                        *slot = Some(chunk);
                    }
                };
                let start = len - c * SWEEP_CHUNK - chunk.len();
                for (i, kn) in chunk.iter_mut().enumerate().rev() {
                    if !sweep(start + i, kn) {
                        stop.store(true, Ordering::Relaxed);
                        break 'sweep;
                    }
                }
            }
            drop(back);
        });
    }
}

/// Knots per chunk of the pipelined sweep: a knot's work and its sweep step
/// take about a microsecond each, so a chunk amortises the hand-over
/// (solver.md §10).
const SWEEP_CHUNK: usize = 32;

impl Environment for Pool {
    fn for_each_knot(
        &mut self,
        knots: &mut [Knot],
        work: &KnotWork<'_>,
        sweep: &mut KnotSweep<'_>,
    ) {
        Pool::for_each_knot(self, knots, work, sweep);
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;
    use std::vec;

    /// Every knot's work once with its index, and the sweep over every knot
    /// from the last down, each after its work, on the calling thread.
    #[test]
    fn work_on_every_knot_once_then_the_sweep_in_order() {
        let caller = std::thread::current().id();
        for threads in [1, 2, 3, 8] {
            let pool = Pool::new(threads).unwrap();
            for len in [0, 1, 31, 32, 33, 65, 129, 1000] {
                let mut knots = vec![Knot::default(); len];
                let calls = AtomicUsize::new(0);
                let mut order = vec![];
                pool.for_each_knot(
                    &mut knots,
                    &|k, kn| {
                        calls.fetch_add(1, Ordering::Relaxed);
                        kn.plan.x[0] += k as f64 + 1.0;
                    },
                    &mut |k, kn| {
                        assert_eq!(std::thread::current().id(), caller);
                        assert_eq!(kn.plan.x[0], k as f64 + 1.0, "swept before its work");
                        kn.plan.x[1] = 1.0;
                        order.push(k);
                        true
                    },
                );
                assert_eq!(calls.load(Ordering::Relaxed), len);
                assert_eq!(order, (0..len).rev().collect::<vec::Vec<_>>());
                for (k, kn) in knots.iter().enumerate() {
                    assert_eq!(
                        kn.plan.x[0],
                        k as f64 + 1.0,
                        "{threads} threads, {len} knots"
                    );
                }
            }
        }
    }

    /// A sweep step that returns `false` is the last one.
    #[test]
    fn the_sweep_ends_at_the_first_false() {
        for threads in [1, 2] {
            let pool = Pool::new(threads).unwrap();
            let mut knots = vec![Knot::default(); 500];
            let mut swept = vec![];
            pool.for_each_knot(&mut knots, &|_, _| {}, &mut |k, _| {
                swept.push(k);
                k != 300
            });
            assert_eq!(swept, (300..500).rev().collect::<vec::Vec<_>>());
        }
    }

    /// With two threads the work runs on both (whichever takes the first
    /// chunk is held up in it long enough for the other to take the rest),
    /// with one on the calling thread alone.
    #[test]
    fn work_runs_on_the_workers_too() {
        let caller = std::thread::current().id();
        for (threads, shared) in [(1, false), (2, true)] {
            let pool = Pool::new(threads).unwrap();
            let len = 8 * SWEEP_CHUNK;
            let mut knots = vec![Knot::default(); len];
            let elsewhere = AtomicUsize::new(0);
            pool.for_each_knot(
                &mut knots,
                &|k, _| {
                    if std::thread::current().id() != caller {
                        elsewhere.fetch_add(1, Ordering::Relaxed);
                    }
                    if k == len - 1 {
                        std::thread::sleep(std::time::Duration::from_millis(200));
                    }
                },
                &mut |_, _| true,
            );
            assert_eq!(
                elsewhere.load(Ordering::Relaxed) > 0,
                shared,
                "{threads} threads"
            );
        }
    }

    #[test]
    fn zero_threads_means_one_per_core() {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        assert_eq!(Pool::new(0).unwrap().threads(), cores);
    }
}
