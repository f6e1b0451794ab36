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
