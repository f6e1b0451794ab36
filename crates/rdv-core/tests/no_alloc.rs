//! Once the workspace exists, `solve` allocates nothing (issue 3): a
//! counting global allocator sees zero allocations during the solve, nor
//! during a replan (shift, retrim and the warm-started solve).
//!
//! Only the solving thread is counted: the test harness's own threads may
//! allocate at any time (a CI run saw 4 allocations that were not the
//! solver's, which allocates through no path: rdv-core has no `alloc`).

#![allow(clippy::expect_used)]

use rdv_core::model::state;
use rdv_core::problem::Problem;
use rdv_core::pronto::{solve, IterationRecord, Knot, Settings, Silent, Status, Workspace};
use rdv_core::scenario::Scenario;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // const-initialised, no destructor: safe to read inside the allocator
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if COUNTED.with(Cell::get) {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
    }
}

#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: forwards to the system allocator with the caller's layout.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwards to the system allocator with the caller's pointer and layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: forwards to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn solve_allocates_nothing() {
    // turn90 exercises the feasibility phase too; a budget keeps it short
    for (sc, k) in [(Scenario::straight(), 0.5), (Scenario::turn90(), 0.5)] {
        let p = Problem::new(&sc, k).expect("valid");
        let mut knots = vec![Knot::default(); p.knots()];
        let mut log = vec![IterationRecord::default(); 100];
        let mut ws = Workspace::new(&mut knots, &mut log);
        let settings = Settings {
            max_iterations: 60,
            ..Settings::default()
        };
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        COUNTED.with(|c| c.set(true));
        let out = solve(&p, &settings, &mut ws, &mut Silent);
        COUNTED.with(|c| c.set(false));
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        assert!(
            matches!(out.status, Status::Converged | Status::IterationLimit),
            "{:?}",
            out.status
        );
        assert!(out.iterations > 0);
        assert_eq!(after - before, 0, "allocations during solve");
    }
}

#[test]
fn replanning_allocates_nothing() {
    let p = Problem::new(&Scenario::straight(), 0.5).expect("valid");
    let mut knots = vec![Knot::default(); p.knots()];
    let mut log = vec![IterationRecord::default(); 100];
    let mut ws = Workspace::new(&mut knots, &mut log);
    assert_eq!(
        solve(&p, &Settings::default(), &mut ws, &mut Silent).status,
        Status::Converged
    );
    // 2 m higher, 1 m/s slower and more wind: shift, retrim, repair, resume
    let mut x = ws.knots()[10].plan.x;
    x[state::EZ] -= 2.0;
    x[state::EV] -= 1.0;
    let mut p2 = p.advance(10, &x).expect("valid");
    p2.model.wind.north += 1.0;
    let warm = Settings {
        warm_start: true,
        ..Settings::default()
    };
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    COUNTED.with(|c| c.set(true));
    ws.shift(10);
    ws.retrim(&p.model, &p2.model.wind);
    let out = solve(&p2, &warm, &mut ws, &mut Silent);
    COUNTED.with(|c| c.set(false));
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert_eq!(out.status, Status::Converged, "{out:?}");
    assert!(out.feasibility_iterations > 0, "{out:?}");
    assert_eq!(after - before, 0, "allocations during the replan");
}

/// A whole flight of the onboard loop allocates nothing: its first plan,
/// then at the control rate every command, monitor check and replan (real
/// time, one Newton step a second) until the UAV is on the ground, then an
/// abort and two seconds of the go-around's climb-out. The
/// truth here is the error dynamics themselves, integrated by RK4 at the
/// control step, in a wind 0.5 m/s off the plan's (the estimate is the
/// truth: what is counted is the loop).
#[test]
fn an_onboard_flight_allocates_nothing() {
    use rdv_core::onboard::{LoopMemory, LoopSettings, Mode, OnboardLoop};
    let p = Problem::new(&Scenario::straight(), 0.5).expect("valid");
    let (mut plan, mut spare) = (
        vec![Knot::default(); p.knots()],
        vec![Knot::default(); p.knots()],
    );
    let mut log = vec![IterationRecord::default(); 64];
    let memory = LoopMemory {
        plan: &mut plan,
        spare: &mut spare,
        log: &mut log,
    };
    let settings = LoopSettings::default();
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    COUNTED.with(|c| c.set(true));
    let (mut onboard, first) =
        OnboardLoop::new(p, Settings::default(), settings, memory, &mut Silent)
            .expect("first plan");
    COUNTED.with(|c| c.set(false));
    assert_eq!(first.status, Status::Converged);
    let mut truth = p.model;
    truth.wind.north += 0.5;
    let dt = 1.0 / settings.control_rate;
    let mut x = p.x0;
    let (mut replans, mut steps) = (0, 0);
    for i in 0.. {
        let t = i as f64 * dt;
        COUNTED.with(|c| c.set(true));
        if onboard.replan_due(t, &x) {
            let r = onboard.replan(t, &x, &truth.wind, &mut Silent);
            replans += usize::from(r.used);
        }
        let mode = onboard.monitor(t, &x);
        let u = onboard.command(t, &x, &truth.wind).u;
        COUNTED.with(|c| c.set(false));
        x = rdv_core::rk4::step(&truth, &x, &u, dt);
        steps += 1;
        if x[state::EZ] >= -0.1 && t > p.descent.spec.t_m
            || mode != Mode::Tracking
            || t > p.time(p.steps)
        {
            break;
        }
    }
    assert!(x[state::EZ] >= -0.1, "the flight ends on the ground");
    // and a commanded go-around: the abort and two seconds of climb-out
    let t = p.time(p.steps);
    COUNTED.with(|c| c.set(true));
    onboard.abort(t);
    for k in 0..100 {
        let u = onboard.command(t + k as f64 * dt, &x, &truth.wind).u;
        x = rdv_core::rk4::step(&truth, &x, &u, dt);
    }
    let mode = onboard.monitor(t + 2.0, &x);
    COUNTED.with(|c| c.set(false));
    assert!(matches!(mode, Mode::GoAround { .. }), "{mode:?}");
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(
        replans > 50 && steps > 3000,
        "{replans} replans, {steps} steps"
    );
    assert_eq!(after - before, 0, "allocations in the loop's calls");
}
