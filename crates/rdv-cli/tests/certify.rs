//! The certificate and the polish (issue 7): the NLP's derivatives against
//! finite differences, the inertia on matrices of known inertia, and the
//! verdicts on solved, polished, perturbed and infeasible trajectories.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use rdv_cli::certify::{certify, CertifyOptions, Inertia, Verdict};
use rdv_cli::inertia::{inertia, InertiaError, Ordering};
use rdv_cli::nlp::{Entry, Nlp, Trajectory};
use rdv_cli::overrides::{Caller, Overrides};
use rdv_cli::polish::{PolishOptions, PolishStatus};
use rdv_cli::scenario_file::ScenarioFile;
use rdv_cli::solve::{solve_scenario, Solution};
use rdv_core::model::{input, NU, NX, NXU};
use rdv_core::problem::Problem;
use rdv_core::rk4::{step, Input, State};
use rdv_core::scenario::{Horizon, Scenario};

/// A deterministic pseudo-random sequence in [-1, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// A short turn90 problem (curved path, wind) and a generic point: the
/// initial trajectory with every state and input perturbed, so neither the
/// dynamics nor any constraint is special there.
fn small_case() -> (Problem, Trajectory) {
    let mut sc = Scenario::turn90();
    sc.horizon = Horizon::Fixed(2.0);
    sc.t_m = 0.5;
    let p = Problem::new(&sc, 0.5).unwrap();
    let mut rng = Lcg(7);
    let u0 = rdv_core::initial::initial_inputs(&p.model, &p.uav0);
    let mut x = vec![p.x0];
    let mut u = Vec::new();
    for _ in 0..p.steps {
        let uk = u0 + Input::from_fn(|i, _| 0.05 * rng.next() * (1.0 + u0[i].abs()));
        let xk = *x.last().unwrap();
        let next = step(&p.model, &xk, &uk, p.dt);
        x.push(next + State::from_fn(|_, _| 0.01 * rng.next()));
        u.push(uk);
    }
    (p, Trajectory { x, u })
}

fn lagrangian(nlp: &Nlp, t: &Trajectory, y_eq: &[f64], y_in: &[f64]) -> f64 {
    let v = nlp.values(t);
    v.cost
        + v.dynamics.iter().zip(y_eq).map(|(a, b)| a * b).sum::<f64>()
        + v.constraints
            .iter()
            .zip(y_in)
            .map(|(a, b)| a * b)
            .sum::<f64>()
}

fn dense(rows: usize, cols: usize, entries: &[Entry]) -> Vec<Vec<f64>> {
    let mut m = vec![vec![0.0; cols]; rows];
    for &(r, c, v) in entries {
        m[r][c] += v;
    }
    m
}

/// The fourth-order central difference of `f` at step `h` from its values
/// at `-2h, -h, h, 2h`.
fn fd4(v: [f64; 4], h: f64) -> f64 {
    (v[0] - 8.0 * v[1] + 8.0 * v[2] - v[3]) / (12.0 * h)
}

/// `exact` agrees with the difference to `1e-6` relative (floor `1e-9`),
/// plus the difference's own round-off `10 eps max|f| / h`.
fn fd_agrees(exact: f64, v: [f64; 4], h: f64) -> bool {
    let round_off = 10.0 * f64::EPSILON * v.iter().fold(0.0f64, |m, x| m.max(x.abs())) / h;
    (exact - fd4(v, h)).abs() <= round_off + 1e-6 * (1e-3 + exact.abs())
}

#[test]
fn nlp_derivatives_match_finite_differences() {
    let (p, t) = small_case();
    let nlp = Nlp::new(&p);
    let w = nlp.pack(&t);
    assert_eq!(nlp.unpack(&w), t, "pack and unpack are inverse");
    let n = nlp.variables();
    let d = nlp.derivatives(&t);
    let jeq = dense(nlp.equalities(), n, &d.dynamics_jacobian);
    let jin = dense(nlp.rows.len(), n, &d.constraint_jacobian);
    let mut rng = Lcg(11);
    let y_eq: Vec<f64> = (0..nlp.equalities()).map(|_| rng.next()).collect();
    let y_in: Vec<f64> = (0..nlp.rows.len()).map(|_| rng.next().abs()).collect();
    let grad_l = nlp.lagrangian_gradient(&d, &y_eq, &y_in);
    let blocks = nlp.hessian_blocks(&t, &y_eq, &y_in);
    for i in 0..n {
        // step 1e-4: truncation O(h^4) and round-off eps |f| / h both far below 1e-6
        let h = 1e-4 * (1.0 + w[i].abs());
        let pts: [Trajectory; 4] = [-2.0, -1.0, 1.0, 2.0].map(|s| {
            let mut wp = w.clone();
            wp[i] += s * h;
            nlp.unpack(&wp)
        });
        let vals = pts.each_ref().map(|t| nlp.values(t));
        let pick = |f: &dyn Fn(&rdv_cli::nlp::Values) -> f64| vals.each_ref().map(f);
        assert!(fd_agrees(d.gradient[i], pick(&|v| v.cost), h), "dJ/dw_{i}");
        for (r, row) in jeq.iter().enumerate() {
            let v = pick(&|v| v.dynamics[r]);
            assert!(
                fd_agrees(row[i], v, h),
                "dh_{r}/dw_{i}: {} vs {}",
                row[i],
                fd4(v, h)
            );
        }
        for (r, row) in jin.iter().enumerate() {
            let v = pick(&|v| v.constraints[r]);
            assert!(
                fd_agrees(row[i], v, h),
                "dc_{r}/dw_{i}: {} vs {}",
                row[i],
                fd4(v, h)
            );
        }
        let l = pts.each_ref().map(|t| lagrangian(&nlp, t, &y_eq, &y_in));
        assert!(
            fd_agrees(grad_l[i], l, h),
            "dL/dw_{i}: {} vs {}",
            grad_l[i],
            fd4(l, h)
        );
        // Hessian column i from differences of the Lagrangian gradient
        let g = pts
            .each_ref()
            .map(|t| nlp.lagrangian_gradient(&nlp.derivatives(t), &y_eq, &y_in));
        let knot_i = (i + NX) / NXU;
        for j in 0..n {
            let knot_j = (j + NX) / NXU;
            let exact = if knot_i == knot_j {
                blocks[knot_i][((i + NX) % NXU, (j + NX) % NXU)]
            } else {
                0.0 // the Lagrangian is separable by knot
            };
            let v = g.each_ref().map(|g| g[j]);
            assert!(
                fd_agrees(exact, v, h),
                "d2L/dw_{i}dw_{j}: {exact} vs {}",
                fd4(v, h)
            );
        }
    }
}

fn upper_of(m: &[Vec<f64>]) -> Vec<Entry> {
    let mut e = Vec::new();
    for (r, row) in m.iter().enumerate() {
        for (c, v) in row.iter().enumerate().skip(r) {
            if *v != 0.0 || r == c {
                e.push((r, c, *v));
            }
        }
    }
    e
}

fn inertia_of(m: &[Vec<f64>]) -> Inertia {
    inertia(m.len(), &upper_of(m), 1e-12, Ordering::Amd).unwrap()
}

fn known(positive: usize, negative: usize, zero: usize) -> Inertia {
    Inertia {
        positive,
        negative,
        zero,
    }
}

#[test]
fn inertia_of_small_matrices_with_known_inertia() {
    assert_eq!(
        inertia_of(&[vec![2.0, 0.0], vec![0.0, -3.0]]),
        known(1, 1, 0)
    );
    // [[2, 1], [1, 2]]: eigenvalues 1 and 3
    assert_eq!(
        inertia_of(&[vec![2.0, 1.0], vec![1.0, 2.0]]),
        known(2, 0, 0)
    );
    // [[1, 2], [2, 1]]: eigenvalues 3 and -1
    assert_eq!(
        inertia_of(&[vec![1.0, 2.0], vec![2.0, 1.0]]),
        known(1, 1, 0)
    );
    // [[0, 1], [1, 0]]: eigenvalues 1 and -1; a zero diagonal, which a
    // factorisation without pivoting cannot start on (a 2x2 pivot)
    assert_eq!(
        inertia_of(&[vec![0.0, 1.0], vec![1.0, 0.0]]),
        known(1, 1, 0)
    );
    // [[1, 1], [1, 1]]: eigenvalues 2 and 0; the factors meet an exactly
    // zero pivot, cannot solve, and no inertia is claimed
    let singular = [vec![1.0, 1.0], vec![1.0, 1.0]];
    let err = inertia(2, &upper_of(&singular), 1e-12, Ordering::Amd).unwrap_err();
    assert!(matches!(err, InertiaError::Unstable(_)), "{err}");
    assert!(err.to_string().contains("singular"), "{err}");
    // a pivot within the zero tolerance (of the equilibrated matrix) counts
    // as zero: eigenvalues about 2 and 5e-16
    assert_eq!(
        inertia(
            2,
            &upper_of(&[vec![1.0, 1.0], vec![1.0, 1.0 + 1e-15]]),
            1e-12,
            Ordering::Amd,
        )
        .unwrap(),
        known(1, 0, 1)
    );
    // equilibration does not change an inertia: diag(1, 1e-15) is positive definite
    assert_eq!(
        inertia_of(&[vec![1.0, 0.0], vec![0.0, 1e-15]]),
        known(2, 0, 0)
    );
    // KKT [[H, a], [a^T, -delta]]: H = diag(1, -1), a = e1: the reduced Hessian
    // (on x1 = 0) is -1, so not (2, 1, 0)
    let d = 1e-4;
    let kkt = |h0: f64, h1: f64| vec![vec![h0, 0.0, 1.0], vec![0.0, h1, 0.0], vec![1.0, 0.0, -d]];
    assert_eq!(inertia_of(&kkt(1.0, -1.0)), known(1, 2, 0));
    // H = diag(-1, 1), same a: H indefinite, reduced Hessian +1 positive definite
    assert_eq!(inertia_of(&kkt(-1.0, 1.0)), known(2, 1, 0));
}

#[test]
fn inertia_agrees_with_eigenvalues_on_random_matrices() {
    let mut rng = Lcg(3);
    for case in 0..200 {
        let n = 2 + case % 7;
        let mut m = vec![vec![0.0; n]; n];
        #[allow(clippy::needless_range_loop)] // symmetric fill: both halves at once
        for r in 0..n {
            for c in r..n {
                // sparse-ish, with a diagonal of either sign
                let v = if r == c {
                    rng.next() * 4.0
                } else if rng.next() > 0.3 {
                    rng.next()
                } else {
                    0.0
                };
                m[r][c] = v;
                m[c][r] = v;
            }
        }
        let a = nalgebra::DMatrix::from_fn(n, n, |r, c| m[r][c]);
        let eig = a.symmetric_eigen().eigenvalues;
        if eig.iter().any(|l| l.abs() < 1e-6) {
            continue; // too close to singular to call
        }
        let expect = known(
            eig.iter().filter(|l| **l > 0.0).count(),
            eig.iter().filter(|l| **l < 0.0).count(),
            0,
        );
        // with Bunch-Kaufman pivoting every such matrix is factorised
        let i = inertia(n, &upper_of(&m), 1e-12, Ordering::Amd);
        assert_eq!(i, Ok(expect), "case {case}: {m:?}");
    }
}

#[test]
fn inertia_of_saddle_point_matrices_with_zero_diagonals() {
    // KKT [[H, A^T], [A, 0]] with H = diag(h) and A = [I I] (n = 2 m): the
    // null space of A is {(z, -z)}, the reduced Hessian diag(h_i + h_{m+i}),
    // and the inertia (positives of the reduced Hessian + m, negatives + m, 0).
    // Every diagonal entry of the constraint block is zero.
    let mut rng = Lcg(11);
    for case in 0..50 {
        let m = 1 + case % 9;
        let n = 2 * m;
        let h: Vec<f64> = (0..n).map(|_| 4.0 * rng.next()).collect();
        let reduced: Vec<f64> = (0..m).map(|i| h[i] + h[m + i]).collect();
        if reduced.iter().any(|r| r.abs() < 1e-3) {
            continue;
        }
        let mut kkt = vec![vec![0.0; n + m]; n + m];
        for (i, hi) in h.iter().enumerate() {
            kkt[i][i] = *hi;
        }
        for i in 0..m {
            for j in [i, m + i] {
                kkt[n + i][j] = 1.0;
                kkt[j][n + i] = 1.0;
            }
        }
        let positive = reduced.iter().filter(|r| **r > 0.0).count();
        let expect = known(positive + m, m - positive + m, 0);
        for ordering in [Ordering::Amd, Ordering::Stagewise { variables: n }] {
            let i = inertia(n + m, &upper_of(&kkt), 1e-12, ordering);
            assert_eq!(i, Ok(expect), "case {case}, {ordering:?}: h = {h:?}");
        }
    }
}

/// The built-in scenario `name` solved at `k`.
fn solved(name: &str, k: f64) -> Solution {
    let (file, _) = ScenarioFile::builtin(name).unwrap();
    solve_scenario(
        &file,
        "",
        k,
        &Overrides::default(),
        Caller::CommandLine,
        &mut |_| {},
    )
    .unwrap()
}

#[test]
fn polished_straight_is_certified_and_perturbations_are_not() {
    let mut sol = solved("straight", 0.5);
    let pronto_cost = sol.outcome.cost;
    let options = CertifyOptions::default();
    // PRONTO's barrier optimum is feasible but, interior, not the hard-constrained optimum
    let raw = certify(&sol.problem, &sol.trajectory(), &options);
    assert_eq!(
        raw.verdict,
        Verdict::FeasibleNotCertified,
        "{:?}",
        raw.reasons
    );
    sol.polish(&PolishOptions::default());
    let report = sol.polish.clone().unwrap();
    assert_eq!(report.status, PolishStatus::Converged);
    assert!(report.cost_after <= pronto_cost, "{report:?}");
    assert!(
        report.cost_after >= pronto_cost * (1.0 - 0.005),
        "{report:?}"
    );
    let cert = sol.certify(&options).clone();
    assert_eq!(
        cert.verdict,
        Verdict::CertifiedLocalOptimum,
        "{:?}",
        cert.reasons
    );
    let st = cert.stationarity.as_ref().unwrap();
    assert!(st.relative < 1e-6, "{st:?}");
    assert!(st.strongly_active > 0, "{st:?}");
    let so = cert.second_order.as_ref().unwrap();
    assert!(so.passed && so.inertia == Some(so.expected), "{so:?}");

    // thrust up by 0.2 N for 10 s from t = 60 s, rolled out: still a
    // trajectory, feasible, but no longer optimal
    let t = sol.trajectory();
    let p = &sol.problem;
    let mut x = vec![p.x0];
    let mut u = t.u.clone();
    for (k, uk) in u.iter_mut().enumerate() {
        if (60.0..70.0).contains(&p.time(k)) {
            uk[input::THRUST] += 0.2;
        }
        let next = step(&p.model, x.last().unwrap(), uk, p.dt);
        x.push(next);
    }
    let perturbed = Trajectory { x, u };
    let cert = certify(p, &perturbed, &options);
    assert_eq!(
        cert.verdict,
        Verdict::FeasibleNotCertified,
        "{:?}",
        cert.reasons
    );
    assert!(
        cert.reasons.iter().any(|r| r.starts_with("not stationary")),
        "{:?}",
        cert.reasons
    );
    assert!(cert.stationarity.unwrap().relative > 1e-3);

    // a roll rate beyond its bound at the last input knot (rolled out, so the
    // dynamics hold): infeasible, with the constraint and the time named
    let mut bad = t.clone();
    let last = bad.u.len() - 1;
    bad.u[last][input::ROLL_RATE] = 1.5 * p.limits.roll_rate_max;
    bad.x[last + 1] = step(&p.model, &bad.x[last], &bad.u[last], p.dt);
    let cert = certify(p, &bad, &options);
    assert_eq!(cert.verdict, Verdict::Infeasible);
    let v = &cert.violations;
    assert_eq!(v.len(), 1, "{v:?}");
    assert_eq!(v[0].constraint, "roll_rate_max");
    assert!((v[0].worst_time_s - p.time(last)).abs() < 1e-9, "{v:?}");
    assert!(
        (v[0].worst - 0.5 * p.limits.roll_rate_max).abs() < 1e-12,
        "{v:?}"
    );
    assert!(
        cert.reasons[0].contains("roll_rate_max")
            && cert.reasons[0].contains(&format!("{:.2} s", p.time(last))),
        "{:?}",
        cert.reasons
    );
}

#[test]
fn turn90_is_reported_infeasible_where_its_start_forces_it() {
    let mut sol = solved("turn90", 0.5);
    let cert = sol.certify(&CertifyOptions::default()).clone();
    assert_eq!(cert.verdict, Verdict::Infeasible);
    assert_eq!(cert.violations.len(), 1, "{:?}", cert.violations);
    let v = &cert.violations[0];
    assert_eq!(v.constraint, "airspeed_max");
    // the first knot after the given start, where 22.5 m/s cannot yet be under 18 m/s
    assert!((v.first_time_s - sol.problem.dt).abs() < 1e-9, "{v:?}");
    assert!(v.last_time_s < 3.0, "{v:?}");
    // against the problem with that bound moved to the trajectory's own
    // values there, the trajectory is feasible and PRONTO's barrier optimum
    // is close to stationary but, interior elsewhere, not certified
    let relaxed = sol.certificate_relaxed.as_ref().unwrap();
    assert_eq!(
        relaxed.verdict,
        Verdict::FeasibleNotCertified,
        "{:?}",
        relaxed.reasons
    );
    assert_eq!(relaxed.moved_bounds.len(), 1);
    let m = &relaxed.moved_bounds[0];
    assert_eq!(m.constraint, "airspeed_max");
    assert_eq!(
        (m.first_time_s, m.last_time_s),
        (v.first_time_s, v.last_time_s)
    );
    // the polish of the problem as stated cannot leave a violation the
    // initial state forces; it says so and keeps the start
    let stated = PolishOptions {
        relax_forced: false,
        ..PolishOptions::default()
    };
    sol.polish(&stated);
    let r = sol.polish.as_ref().unwrap();
    assert!(matches!(r.status, PolishStatus::QpFailed(_)), "{r:?}");
    assert_eq!(r.cost_after, r.cost_before);
    assert!(r.moved_bounds.is_empty() && r.shifts.is_none());
}

#[test]
fn trajectory_arrays_round_trip() {
    let (_, t) = small_case();
    let (x, u) = t.to_arrays();
    assert_eq!(x.len(), u.len());
    assert_eq!(Trajectory::from_arrays(&x, &u), t);
    let _: [f64; NU] = u[0];
}

#[test]
fn polish_moves_only_the_forced_bounds_and_improves_on_pronto() {
    // turn90's start on a 30 s horizon: the airspeed violation of the first
    // 2 s is forced; the polish works on the problem with those bounds moved
    let mut sc = Scenario::turn90();
    sc.horizon = Horizon::Fixed(30.0);
    let p = Problem::new(&sc, 0.5).unwrap();
    let mut knots = vec![rdv_core::pronto::Knot::default(); p.knots()];
    let mut log = vec![rdv_core::pronto::IterationRecord::default(); 4000];
    let mut ws = rdv_core::pronto::Workspace::new(&mut knots, &mut log);
    let settings = rdv_core::pronto::Settings::default();
    let outcome = rdv_core::pronto::solve(&p, &settings, &mut ws, &mut rdv_core::pronto::Silent);
    assert_eq!(outcome.status, rdv_core::pronto::Status::Converged);
    let kn = ws.knots();
    let t = Trajectory {
        x: kn.iter().map(|k| k.plan.x).collect(),
        u: kn.iter().take(p.steps).map(|k| k.plan.u).collect(),
    };
    let (polished, report) = rdv_cli::polish::polish(&p, &t, &PolishOptions::default());
    assert_eq!(report.moved_bounds.len(), 1, "{report:?}");
    assert_eq!(report.moved_bounds[0].constraint, "airspeed_max");
    assert!(report.moved_bounds[0].last_time_s < 3.0);
    assert!(report.cost_after < report.cost_before, "{report:?}");
    let shifts = report.shifts.clone().unwrap();
    let options = CertifyOptions::default();
    let relaxed = rdv_cli::certify::certify_with_shifts(&p, &polished, &shifts, &options);
    assert_ne!(
        relaxed.verdict,
        Verdict::Infeasible,
        "{:?}",
        relaxed.reasons
    );
    let st = relaxed.stationarity.as_ref().unwrap();
    assert!(st.relative < 1e-6, "{st:?} {report:?}");
    // against the problem as stated it stays infeasible, at the start only
    let stated = certify(&p, &polished, &options);
    assert_eq!(stated.verdict, Verdict::Infeasible);
    assert!(stated
        .violations
        .iter()
        .all(|v| v.constraint == "airspeed_max" && v.last_time_s < 3.0));
}

/// Issue 22's second-order check on turn90: after two SQP iterations of the
/// polish (against the problem with the forced airspeed bound moved),
/// 1,500+ constraints are strongly active and the KKT matrix has 30,000
/// rows; the stagewise `L B L^T` reads its inertia, and it is a strict
/// local minimum's.
#[test]
fn turn90s_polished_trajectory_passes_the_second_order_check() {
    let mut sol = solved("turn90", 0.5);
    sol.polish(&PolishOptions {
        max_iterations: 2,
        ..PolishOptions::default()
    });
    sol.certify(&CertifyOptions::default());
    let cert = sol.certificate_relaxed.as_ref().unwrap();
    let st = cert.stationarity.as_ref().unwrap();
    assert!(st.strongly_active > 1200, "{st:?}");
    let so = cert.second_order.as_ref().unwrap();
    assert!(so.detail.is_none(), "{so:?}");
    assert_eq!(so.inertia, Some(so.expected), "{so:?}");
    assert!(so.passed && so.expected.negative > 10_000, "{so:?}");
    assert_eq!(
        cert.verdict,
        Verdict::CertifiedLocalOptimum,
        "{:?}",
        cert.reasons
    );
}
