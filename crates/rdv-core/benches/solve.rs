//! Full solves (issue 3): straight, k_aggr = 0.5, dt = 0.1, from SPEC 8's
//! initial trajectory; prints the iteration count and where one solve's
//! time goes.
#![allow(missing_docs, clippy::unwrap_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use rdv_core::problem::Problem;
use rdv_core::pronto::{solve, Environment, IterationRecord, Knot, Settings, Workspace};
use rdv_core::scenario::Scenario;
use std::time::Instant;

struct Clock(Instant);
impl Environment for Clock {
    fn now(&mut self) -> Option<f64> {
        Some(self.0.elapsed().as_secs_f64())
    }
}

fn bench(c: &mut Criterion) {
    let p = Problem::new(&Scenario::straight(), 0.5).unwrap();
    let mut knots = vec![Knot::default(); p.knots()];
    let mut log = vec![IterationRecord::default(); 4000];
    let settings = Settings::default();
    {
        let mut ws = Workspace::new(&mut knots, &mut log);
        let out = solve(&p, &settings, &mut ws, &mut Clock(Instant::now()));
        let t = out.timing;
        let per = |v: f64| 1e3 * v / out.iterations as f64;
        eprintln!(
            "straight k_aggr 0.5: {:?}, {} iterations, {} knots, {} B/knot; per iteration: linearisation {:.2} ms, direction {:.2} ms, line search {:.2} ms",
            out.status,
            out.iterations,
            p.knots(),
            Workspace::bytes_per_knot(),
            per(t.linearisation),
            per(t.direction),
            per(t.line_search)
        );
    }
    let mut g = c.benchmark_group("solve");
    g.sample_size(10);
    g.bench_function("straight_k0.5_dt0.1", |b| {
        b.iter(|| {
            let mut ws = Workspace::new(&mut knots, &mut log);
            solve(&p, &settings, &mut ws, &mut Clock(Instant::now()))
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
