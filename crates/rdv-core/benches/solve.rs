//! Full solves from model.md §8's initial trajectory: straight, k_aggr 0, 0.5, 1
//! at dt 0.1 and 0.05 (turn90 k_aggr 0.5 at both too with
//! `RDV_BENCH_TURN90=1`: 15 to 40 s a solve); and a warm-started replan
//! against the cold solve of the same problem (receding horizon: one second
//! later, 0.2 m higher and 0.05 m/s slower than planned; `replan_large`: 2 m
//! and 1 m/s; `replan_wind`: the wind's north component 1 m/s up, the plan's
//! inputs retrimmed to it). Prints the
//! iteration count and where one solve's time goes. Each solve runs on the
//! calling thread, and again (`_threads2`) with the per-knot work on a pool
//! of two worker threads (feature `parallel`).
//!
//! `iteration`: one PRONTO iteration, a last-stage Gauss-Newton iteration
//! with a full step (one search direction: Jacobians, cost derivatives, the
//! Riccati sweep and the forward pass, the regulator being the stage's
//! already; one projection and evaluation), timed inside real solves of
//! straight `k_aggr = 0.5` from the iteration records' clock: the mean over
//! the solve's qualifying iterations, each preceded by one in the same
//! stage.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use rdv_core::model::state;
use rdv_core::parallel::Pool;
use rdv_core::problem::Problem;
use rdv_core::pronto::{
    solve, solve_real_time, Environment, IterationRecord, Knot, KnotSweep, KnotWork, Settings,
    Workspace,
};
use rdv_core::scenario::Scenario;
use std::time::{Duration, Instant};

struct Clock<'a>(Instant, &'a Pool);
impl Environment for Clock<'_> {
    fn now(&mut self) -> Option<f64> {
        Some(self.0.elapsed().as_secs_f64())
    }
    fn for_each_knot(
        &mut self,
        knots: &mut [Knot],
        work: &KnotWork<'_>,
        sweep: &mut KnotSweep<'_>,
    ) {
        self.1.for_each_knot(knots, work, sweep);
    }
}

fn solve_into(
    p: &Problem,
    settings: &Settings,
    knots: &mut [Knot],
    log: &mut [IterationRecord],
    pool: &Pool,
) -> usize {
    let mut ws = Workspace::new(knots, log);
    solve(p, settings, &mut ws, &mut Clock(Instant::now(), pool)).iterations
}

/// Cold solves of the paper's scenarios on one thread and two.
fn bench_solves(c: &mut Criterion) {
    let settings = Settings::default();
    // one thread: the calling one, as the trait's default
    let (one, two) = (Pool::new(1).unwrap(), Pool::new(2).unwrap());
    let mut log = vec![IterationRecord::default(); 4000];
    let mut g = c.benchmark_group("solve");
    g.sample_size(10);
    let mut cases = vec![];
    for dt in [0.1, 0.05] {
        for k in [0.0, 0.5, 1.0] {
            cases.push(("straight", Scenario::straight(), k, dt));
        }
    }
    if std::env::var_os("RDV_BENCH_TURN90").is_some() {
        for dt in [0.1, 0.05] {
            cases.push(("turn90", Scenario::turn90(), 0.5, dt));
        }
    }
    for (name, mut sc, k, dt) in cases {
        sc.dt = dt;
        let p = Problem::new(&sc, k).unwrap();
        let mut knots = vec![Knot::default(); p.knots()];
        {
            let mut ws = Workspace::new(&mut knots, &mut log);
            let out = solve(&p, &settings, &mut ws, &mut Clock(Instant::now(), &one));
            let t = out.timing;
            let per = |v: f64| 1e3 * v / out.iterations.max(1) as f64;
            eprintln!(
                "{name} k_aggr {k} dt {dt}: {:?}, {} iterations, {} knots, {} B/knot; per iteration: direction {:.2} ms, line search {:.2} ms",
                out.status,
                out.iterations,
                p.knots(),
                Workspace::bytes_per_knot(),
                per(t.direction),
                per(t.line_search)
            );
        }
        g.bench_function(format!("{name}_k{k}_dt{dt}"), |b| {
            b.iter(|| solve_into(&p, &settings, &mut knots, &mut log, &one))
        });
        g.bench_function(format!("{name}_k{k}_dt{dt}_threads2"), |b| {
            b.iter(|| solve_into(&p, &settings, &mut knots, &mut log, &two))
        });
    }
    g.finish();
}

/// One PRONTO iteration, as the solver's own clock sees it in a solve.
fn bench_iteration(c: &mut Criterion) {
    let settings = Settings::default();
    let (one, two) = (Pool::new(1).unwrap(), Pool::new(2).unwrap());
    let mut log = vec![IterationRecord::default(); 4000];
    let mut g = c.benchmark_group("iteration");
    g.sample_size(10);
    // criterion sizes its runs by the time reported, a fraction of each solve's
    g.warm_up_time(Duration::from_millis(200));
    g.measurement_time(Duration::from_secs(1));
    for dt in [0.1, 0.05] {
        let mut sc = Scenario::straight();
        sc.dt = dt;
        let p = Problem::new(&sc, 0.5).unwrap();
        let mut knots = vec![Knot::default(); p.knots()];
        for (suffix, pool) in [("", &one), ("_threads2", &two)] {
            g.bench_function(format!("straight_k0.5_dt{dt}{suffix}"), |b| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        let mut ws = Workspace::new(&mut knots, &mut log);
                        solve(&p, &settings, &mut ws, &mut Clock(Instant::now(), pool));
                        let t = last_stage_iteration(ws.log(), settings.eps_final);
                        total += Duration::from_secs_f64(t);
                    }
                    total
                })
            });
        }
    }
    g.finish();
}

/// Replanning: the cold solve of the advanced problem against a warm start
/// from the shifted plan, after a small disturbance (the shifted plan stays
/// feasible), a large one (repaired on a window) and a wind change (the
/// plan's inputs retrimmed; the same wind leaves them be).
fn bench_replans(c: &mut Criterion) {
    let settings = Settings::default();
    let one = Pool::new(1).unwrap();
    let mut log = vec![IterationRecord::default(); 4000];
    let p = Problem::new(&Scenario::straight(), 0.5).unwrap();
    let mut plan = vec![Knot::default(); p.knots()];
    solve_into(&p, &settings, &mut plan, &mut log, &one);
    let ahead = 10;
    let warm = Settings {
        warm_start: true,
        ..settings
    };
    for (group, higher, slower, wind) in [
        ("replan", 0.2, 0.05, 0.0),
        ("replan_large", 2.0, 1.0, 0.0),
        ("replan_wind", 0.0, 0.0, 1.0),
    ] {
        let (p2, shifted) = disturbed(&p, &plan, ahead, higher, slower, wind);
        let mut knots = vec![Knot::default(); p.knots()];
        eprintln!(
            "{group} ({higher} m higher, {slower} m/s slower, wind north {wind} m/s up): cold {} iterations, warm {}",
            solve_into(&p2, &settings, &mut knots, &mut log, &one),
            {
                knots.copy_from_slice(&shifted);
                solve_into(&p2, &warm, &mut knots, &mut log, &one)
            }
        );
        let mut g = c.benchmark_group(group);
        g.sample_size(10);
        g.bench_function("cold", |b| {
            b.iter(|| solve_into(&p2, &settings, &mut knots, &mut log, &one))
        });
        g.bench_function("warm", |b| {
            b.iter_batched_ref(
                || shifted.clone(),
                |k| solve_into(&p2, &warm, k, &mut log, &one),
                BatchSize::LargeInput,
            )
        });
        g.finish();
    }
}

/// The replan `ahead` knots into `plan` (of `p`) after the UAV is found
/// `higher` m higher and `slower` m/s slower than planned and the wind
/// estimate moved `wind` m/s north: the advanced problem and the plan
/// shifted and retrimmed for it.
fn disturbed(
    p: &Problem,
    plan: &[Knot],
    ahead: usize,
    higher: f64,
    slower: f64,
    wind: f64,
) -> (Problem, Vec<Knot>) {
    let mut x = plan[ahead].plan.x;
    x[state::EZ] -= higher;
    x[state::EV] -= slower;
    let mut p2 = p.advance(ahead, &x).unwrap();
    p2.model.wind.north += wind;
    let mut shifted = plan.to_vec();
    let mut ws = Workspace::new(&mut shifted, &mut []);
    ws.shift(ahead);
    ws.retrim(&p.model, &p2.model.wind);
    (p2, shifted)
}

/// Mean time \[s\] of the logged last-stage Gauss-Newton iterations with a
/// full step that follow one of the same stage (so that the time between
/// their records is theirs alone); panics if the solve had none.
fn last_stage_iteration(log: &[IterationRecord], eps_final: f64) -> f64 {
    let times: Vec<f64> = log
        .windows(2)
        .filter(|w| {
            let (a, b) = (&w[0], &w[1]);
            a.stage == b.stage
                && b.eps <= eps_final * (1.0 + 1e-12)
                && b.step == 1.0
                && b.first_order
        })
        .map(|w| w[1].elapsed - w[0].elapsed)
        .collect();
    assert!(!times.is_empty(), "no last-stage full-step iteration");
    times.iter().sum::<f64>() / times.len() as f64
}

/// The onboard loop's real-time replan (solver.md §8): one Newton step at
/// the last stage from the plan shifted a second, after a small disturbance
/// of the state (0.2 m, 0.05 m/s) and after a wind change (north 0.5 m/s,
/// retrimmed), on one thread.
fn bench_real_time(c: &mut Criterion) {
    let settings = Settings::default();
    let one = Pool::new(1).unwrap();
    let mut log = vec![IterationRecord::default(); 16];
    let p = Problem::new(&Scenario::straight(), 0.5).unwrap();
    let mut plan = vec![Knot::default(); p.knots()];
    solve_into(&p, &settings, &mut plan, &mut log, &one);
    let ahead = 10;
    let mut g = c.benchmark_group("replan_real_time");
    g.sample_size(20);
    for (name, higher, slower, wind) in [("state", 0.2, 0.05, 0.0), ("wind", 0.0, 0.0, 0.5)] {
        let (p2, shifted) = disturbed(&p, &plan, ahead, higher, slower, wind);
        g.bench_function(name, |b| {
            b.iter_batched_ref(
                || shifted.clone(),
                |k| {
                    let mut ws = Workspace::new(k, &mut log);
                    solve_real_time(&p2, &settings, 1, &mut ws, &mut Clock(Instant::now(), &one))
                        .iterations
                },
                BatchSize::LargeInput,
            )
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    bench_solves,
    bench_iteration,
    bench_replans,
    bench_real_time
);
criterion_main!(benches);
