//! Solve one scenario and print the iteration log: `cargo run --release -p rdv-core --example solve -- straight 0.5`
//! (`RDV_THREADS=2`: the per-knot work on two threads; `DT=0.05`: another time step;
//! `INITIAL=straight`: the initial trajectory of model.md §8).
#![allow(missing_docs, clippy::unwrap_used, clippy::panic)]
use rdv_core::problem::Problem;
use rdv_core::pronto::{solve, Environment, IterationRecord, Knot, Settings, Workspace};
use rdv_core::scenario::Scenario;
use std::time::Instant;

struct Env(Instant, rdv_core::parallel::Pool);
impl Environment for Env {
    fn for_each_knot(
        &mut self,
        knots: &mut [Knot],
        work: &rdv_core::pronto::KnotWork<'_>,
        sweep: &mut rdv_core::pronto::KnotSweep<'_>,
    ) {
        self.1.for_each_knot(knots, work, sweep);
    }
    fn now(&mut self) -> Option<f64> {
        Some(self.0.elapsed().as_secs_f64())
    }
    fn iteration(&mut self, r: &IterationRecord) {
        eprintln!(
            "it {:3} st {} eps {:.0e} cost {:10.5} bar {:11.4e} dec {:9.2e} step {:.3} fo {} viol {:9.2e} t {:.3}",
            r.iteration, r.stage, r.eps, r.cost, r.barrier, r.decrement, r.step, r.first_order as u8, r.worst_violation, r.elapsed
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let sc = match args.get(1).map(|s| s.as_str()) {
        Some("turn90") => Scenario::turn90(),
        _ => Scenario::straight(),
    };
    let k: f64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(0.5);
    let mut sc = sc;
    if let Some(dt) = std::env::var("DT").ok().map(|v| v.parse::<f64>().unwrap()) {
        sc.dt = dt;
    }
    let p = Problem::new(&sc, k).unwrap();
    let mut knots = vec![Knot::default(); p.knots()];
    let mut log = vec![IterationRecord::default(); 1000];
    let mut ws = Workspace::new(&mut knots, &mut log);
    let tol: f64 = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(1e-10);
    let mut settings = Settings {
        tolerance: tol,
        ..Settings::default()
    };
    let env = |k: &str| std::env::var(k).ok().map(|v| v.parse::<f64>().unwrap());
    if let Ok(v) = std::env::var("INITIAL") {
        use rdv_core::pronto::Initial;
        settings.initial = match v.as_str() {
            "straight" => Initial::Straight,
            "projected" => Initial::Projected,
            _ => panic!("INITIAL={v}: straight or projected"),
        };
    }
    if let Some(v) = env("EPS0") {
        settings.eps_initial = v;
    }
    if let Some(v) = env("FTS") {
        settings.feasibility_tracking_scale = v;
    }
    if let Some(v) = env("RHO") {
        settings.violation_weight = v;
    }
    if let Some(v) = env("MAXIT") {
        settings.max_iterations = v as usize;
    }
    if let Some(v) = env("FEF") {
        settings.feasibility_eps_final = v;
    }
    if let Some(v) = env("DELTA0") {
        settings.delta_initial = v;
    }
    if let Some(v) = env("DF") {
        settings.delta_factor = v;
    }
    if let Some(v) = env("FOI") {
        settings.first_order_iterations = v as usize;
    }
    if let Some(v) = env("EFAC") {
        settings.eps_factor = v;
    }
    if let Some(v) = env("STOL") {
        settings.stage_tolerance = v;
    }
    if let Some(v) = env("SWITCH") {
        settings.second_order_switch = v as usize;
    }
    if let Some(v) = env("SECOND") {
        use rdv_core::pronto::Curvature;
        settings.second_order = [Curvature::None, Curvature::Cost, Curvature::Full][v as usize];
    }
    if let Some(v) = env("EF") {
        settings.eps_final = v;
    }
    let threads = std::env::var("RDV_THREADS").map_or(1, |t| t.parse().unwrap());
    let pool = rdv_core::parallel::Pool::new(threads).unwrap();
    let out = solve(&p, &settings, &mut ws, &mut Env(Instant::now(), pool));
    println!("{out:?}");
    let rep = rdv_core::solution::ConstraintReport::new(&p, ws.knots());
    for (info, st) in rdv_core::constraints::CONSTRAINTS
        .iter()
        .zip(rep.stats.iter())
    {
        if st.violated_knots > 0 || st.active_knots > 0 {
            println!(
                "{:22} worst {:9.3e} {} at t={:6.1} violated {:5} [{:.1}..{:.1}] active {:5}/{}",
                info.name,
                st.worst_violation,
                info.unit,
                p.time(st.worst_knot),
                st.violated_knots,
                p.time(st.first_violated),
                p.time(st.last_violated),
                st.active_knots,
                st.applicable_knots
            );
        }
    }
    println!(
        "rendezvous {:?} predicted {:.3}",
        rdv_core::solution::rendezvous(&p, ws.knots()),
        p.descent.rendezvous_time
    );
    println!("gap {:e}", rdv_core::solution::dynamics_gap(&p, ws.knots()));
    println!("bytes/knot {}", Workspace::bytes_per_knot());
}
