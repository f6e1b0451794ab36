//! Physics tests of the models (issue 2): cross-checks between coordinate
//! systems, equilibria, the check values of docs/model.md §7, the initial
//! trajectory, paths.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

mod common;
use common::{random_point, turn_model, Rng};
use rdv_core::desired::{glide_angle, trim};
use rdv_core::initial::rollout;
use rdv_core::model::{input, state, Model, UavState, UgvState, NU, NX};
use rdv_core::path::{Path, Segment};
use rdv_core::rk4::{step, Input, State};
use rdv_core::scenario::Scenario;
use rdv_core::wind::{air_data, ground_velocity, Wind};

/// Integrates the inertial UAV and UGV models side by side and the error
/// dynamics, both by RK4 with the same inputs, and returns the worst position
fn inertial_vs_error(sc: &Scenario, seconds: f64, dt: f64) -> f64 {
    let model = sc.model();
    let mut a = sc.uav0;
    let mut g = sc.ugv0();
    let mut x = State::from(model.to_error(&a, &g));
    let steps = (seconds / dt).round() as usize;
    let mut worst = 0.0f64;
    for k in 0..steps {
        let t = k as f64 * dt;
        let air = air_data(a.speed, a.course, a.flight_path, &model.wind);
        let (thrust, cl) = trim(&model.uav, air.airspeed, 0.0);
        // a manoeuvre that exercises every term: rolling, climbing, UGV accelerating
        let u = [
            thrust + 0.3 * (0.1 * t).sin(),
            0.05 * (0.3 * t).sin(),
            cl * (1.0 + 0.03 * (0.2 * t).cos()),
            0.4 * (0.15 * t).sin(),
        ];
        let rk_a = |s: &UavState, k: &UavState, h: f64| UavState {
            position: core::array::from_fn(|i| s.position[i] + h * k.position[i]),
            speed: s.speed + h * k.speed,
            flight_path: s.flight_path + h * k.flight_path,
            course: s.course + h * k.course,
            roll: s.roll + h * k.roll,
        };
        let rk_g = |s: &UgvState, k: &UgvState, h: f64| UgvState {
            position: core::array::from_fn(|i| s.position[i] + h * k.position[i]),
            speed: s.speed + h * k.speed,
            arc_length: s.arc_length + h * k.arc_length,
        };
        let ka1 = model.uav_dynamics(&a, &u);
        let kg1 = model.ugv_dynamics(&g, &u);
        let ka2 = model.uav_dynamics(&rk_a(&a, &ka1, dt / 2.0), &u);
        let kg2 = model.ugv_dynamics(&rk_g(&g, &kg1, dt / 2.0), &u);
        let ka3 = model.uav_dynamics(&rk_a(&a, &ka2, dt / 2.0), &u);
        let kg3 = model.ugv_dynamics(&rk_g(&g, &kg2, dt / 2.0), &u);
        let ka4 = model.uav_dynamics(&rk_a(&a, &ka3, dt), &u);
        let kg4 = model.ugv_dynamics(&rk_g(&g, &kg3, dt), &u);
        let comb_a = |a1: &UavState, a2: &UavState, a3: &UavState, a4: &UavState| UavState {
            position: core::array::from_fn(|i| {
                a1.position[i] + 2.0 * a2.position[i] + 2.0 * a3.position[i] + a4.position[i]
            }),
            speed: a1.speed + 2.0 * a2.speed + 2.0 * a3.speed + a4.speed,
            flight_path: a1.flight_path
                + 2.0 * a2.flight_path
                + 2.0 * a3.flight_path
                + a4.flight_path,
            course: a1.course + 2.0 * a2.course + 2.0 * a3.course + a4.course,
            roll: a1.roll + 2.0 * a2.roll + 2.0 * a3.roll + a4.roll,
        };
        let comb_g = |g1: &UgvState, g2: &UgvState, g3: &UgvState, g4: &UgvState| UgvState {
            position: core::array::from_fn(|i| {
                g1.position[i] + 2.0 * g2.position[i] + 2.0 * g3.position[i] + g4.position[i]
            }),
            speed: g1.speed + 2.0 * g2.speed + 2.0 * g3.speed + g4.speed,
            arc_length: g1.arc_length + 2.0 * g2.arc_length + 2.0 * g3.arc_length + g4.arc_length,
        };
        a = rk_a(&a, &comb_a(&ka1, &ka2, &ka3, &ka4), dt / 6.0);
        g = rk_g(&g, &comb_g(&kg1, &kg2, &kg3, &kg4), dt / 6.0);
        x = step(&model, &x, &Input::from(u), dt);
        let e = model.to_error(&a, &g);
        for i in [state::EX, state::EY, state::EZ] {
            worst = worst.max((e[i] - x[i]).abs());
        }
    }
    worst
}

#[test]
fn error_dynamics_equal_inertial_models_straight() {
    let gap = inertial_vs_error(&Scenario::straight(), 60.0, 0.01);
    assert!(gap < 1e-6, "straight: {gap:e} m");
}

#[test]
fn error_dynamics_equal_inertial_models_through_turn() {
    let mut sc = Scenario::turn90();
    // start 300 m before the turn so the 60 s window crosses it
    sc.path = Path::new(
        &[
            Segment::Straight { length: 300.0 },
            Segment::Arc {
                radius: 35.0,
                angle: std::f64::consts::FRAC_PI_2,
            },
            Segment::Straight { length: 1200.0 },
        ],
        [0.0, 0.0],
        0.0,
        10.0,
    )
    .unwrap();
    sc.ugv_speed0 = 9.0;
    let gap = inertial_vs_error(&sc, 60.0, 0.01);
    assert!(gap < 1e-6, "turn: {gap:e} m");
}

#[test]
fn trims_are_equilibria_in_wind() {
    let sc = Scenario::straight();
    let mut model = sc.model();
    model.wind = Wind {
        north: -4.33,
        east: 2.5,
        down: 0.7,
    };
    for v in [13.0, 16.0, 19.0] {
        for chi in [0.0, 1.0, 2.5, -2.0] {
            for gamma in [0.0, -0.06, 0.04] {
                let mut x = [0.0; NX];
                x[state::EV] = 0.5;
                x[state::VG] = v - 0.5;
                x[state::EGAMMA] = gamma;
                x[state::ECHI] = chi - model.path.heading_at(x[state::SG]);
                let air = air_data(v, chi, gamma, &model.wind);
                let (thrust, cl) = trim(&model.uav, air.airspeed, gamma);
                let u = [thrust, 0.0, cl, 0.0];
                let f = model.error_dynamics(&x, &u);
                assert!(f[state::EV].abs() < 1e-10, "dv/dt {}", f[state::EV]);
                assert!(
                    f[state::EGAMMA].abs() < 1e-10,
                    "dgamma/dt {}",
                    f[state::EGAMMA]
                );
            }
        }
    }
}

#[test]
fn retrimmed_inputs_keep_the_accelerations_under_a_new_wind() {
    let planned = turn_model();
    let winds = [
        Wind {
            north: 1.0,
            ..planned.wind
        },
        Wind {
            north: -3.0,
            east: 4.0,
            down: 0.5,
        },
    ];
    let mut rng = Rng(0x5eed_0f3a_1120_24aa);
    let mut worst = 0.0f64;
    for w in &winds {
        let now = Model {
            wind: *w,
            ..planned
        };
        for _ in 0..200 {
            let (x, u) = random_point(&mut rng);
            let r = planned.retrim(w, &x, &u);
            assert_eq!((r[input::ROLL_RATE], r[input::ACCEL]), (u[1], u[3]));
            let (f0, f1) = (planned.error_dynamics(&x, &u), now.error_dynamics(&x, &r));
            // speed and flight path rates as planned; the kinematics do not
            // see the wind; the course rate changes by the crab's cosine
            for i in [state::EV, state::EGAMMA] {
                worst = worst.max(rel(f1[i], f0[i]));
            }
            for i in [
                state::EX,
                state::EY,
                state::EZ,
                state::EPHI,
                state::VG,
                state::SG,
            ] {
                assert_eq!(f1[i], f0[i]);
            }
            let v = x[state::EV] + x[state::VG];
            let chi = x[state::ECHI] + planned.path.heading_at(x[state::SG]);
            let crab = |w: &Wind| air_data(v, chi, x[state::EGAMMA], w).crab_cos;
            let turn = planned.path.curvature(x[state::SG]) * x[state::VG];
            let course_rate = (f0[state::ECHI] + turn) * crab(w) / crab(&planned.wind);
            worst = worst.max(rel(f1[state::ECHI] + turn, course_rate));
        }
        // a trim under the planned wind maps to the trim under the new one
        let mut x = [0.0; NX];
        x[state::VG] = 14.0;
        x[state::EGAMMA] = -0.05;
        let trim_in = |w: &Wind| {
            let a = air_data(14.0, planned.path.heading_at(0.0), -0.05, w);
            let (thrust, cl) = trim(&planned.uav, a.airspeed, -0.05);
            [thrust, 0.0, cl, 0.0]
        };
        let (t0, t1) = (trim_in(&planned.wind), trim_in(w));
        let r = planned.retrim(w, &x, &t0);
        worst = worst.max(rel_vec(&r, &t1));
    }
    assert!(worst < 1e-12, "{worst:e}");
    // the planned wind changes nothing, to the bit
    let (x, u) = random_point(&mut rng);
    assert_eq!(planned.retrim(&planned.wind, &x, &u), u);
    // a wind that stops the air (airspeed 0) leaves the inputs as they were
    let mut x = [0.0; NX];
    x[state::VG] = 12.0;
    let g = ground_velocity(12.0, planned.path.heading_at(0.0), 0.0, &Wind::default());
    let calm = Wind {
        north: g[0],
        east: g[1],
        down: g[2],
    };
    let u = [1.0, 0.0, 0.4, 0.0];
    assert_eq!(planned.retrim(&calm, &x, &u), u);
}

/// `|a - b|` relative to `1 + |b|`.
fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / (1.0 + b.abs())
}

/// The largest [`rel`] over the entries.
fn rel_vec(a: &[f64; NU], b: &[f64; NU]) -> f64 {
    a.iter()
        .zip(b.iter())
        .map(|(a, b)| rel(*a, *b))
        .fold(0.0, f64::max)
}

/// `|value - printed| <= half a unit of the printed last digit`.
fn to_digits(value: f64, printed: f64, decimals: i32) {
    let half = 0.5 * 10f64.powi(-decimals);
    assert!(
        (value - printed).abs() <= half,
        "{value} vs printed {printed}"
    );
}

#[test]
fn spec7_check_table() {
    let sc = Scenario::straight();
    let table = [
        (0.0, -0.025003, 2000.000, 126.525),
        (0.25, -0.038382, 1303.023, 82.433),
        (0.5, -0.051761, 966.412, 61.138),
        (0.75, -0.065140, 768.121, 48.593),
        (1.0, -0.078519, 637.442, 40.326),
    ];
    let d = sc.descent(0.0);
    to_digits(d.gamma_0, -0.0250026, 7);
    to_digits(d.gamma_1, -0.0785191, 7);
    to_digits(d.gamma_1.to_degrees(), -4.4988, 4);
    to_digits(glide_angle(&sc.uav, sc.limits.airspeed_max), -0.0785191, 7);
    for (k, gd, sr, t) in table {
        let d = sc.descent(k);
        to_digits(d.gamma_d, gd, 6);
        to_digits(d.s_r, sr, 3);
        to_digits(d.rendezvous_time, t, 3);
        // the desired height reaches 0 exactly at the predicted time
        let (_, z) = d.speed_height(sc.t_m + d.rendezvous_time * (1.0 - 1e-12));
        assert!(z.abs() < 1e-6);
    }
}

/// The steady zero-thrust straight flight of model.md §2 at airspeed `va`
/// in still air, without the small-angle form: `L = m g cos(gamma)`,
/// `sin(gamma) = -D / (m g)`, by fixed-point iteration \[rad\].
fn exact_glide(sc: &Scenario, va: f64) -> f64 {
    let u = &sc.uav;
    let (w, q) = (
        u.mass * u.gravity,
        0.5 * u.air_density * va * va * u.wing_area,
    );
    let mut gamma = 0.0f64;
    for _ in 0..50 {
        let cl = w * gamma.cos() / q;
        gamma = (-q * (u.drag_zero_lift + u.drag_induced * cl * cl) / w).asin();
    }
    gamma
}

#[test]
fn the_glide_airspeed_sets_the_steepest_descent() {
    // model.md §7 takes gamma_1 at v_max; a scenario may take it at the
    // approach airspeed (13.8 m/s), which the desired curve slows to
    let mut sc = Scenario::straight();
    assert_eq!(sc.glide_airspeed, sc.limits.airspeed_max);
    to_digits(sc.descent(1.0).gamma_1, exact_glide(&sc, 20.0), 4);
    sc.glide_airspeed = 13.8;
    let d = sc.descent(1.0);
    // q = 30.20 Pa, C_L = 0.5067, C_D = 0.02793: -D / L = -0.0551159
    to_digits(d.gamma_1, -0.0551159, 7);
    to_digits(d.gamma_1, exact_glide(&sc, 13.8), 4);
    assert_eq!(d.gamma_d, d.gamma_1);
    // k_aggr = 0 does not depend on it
    let (k0, paper0) = (sc.descent(0.0), Scenario::straight().descent(0.0));
    assert_eq!((k0.gamma_d, k0.s_r), (paper0.gamma_d, paper0.s_r));
    // a shallower k = 1 descent is longer and slower
    let paper = Scenario::straight().descent(1.0);
    assert!(d.s_r > paper.s_r && d.rendezvous_time > paper.rendezvous_time);
    assert!(rdv_core::validate::scenario(&sc, 1.0).is_ok());
    for bad in [11.9, 20.1, f64::NAN] {
        sc.glide_airspeed = bad;
        let e = rdv_core::validate::scenario(&sc, 1.0).unwrap_err();
        assert_eq!(e.field, "glide_airspeed", "{bad}");
    }
}

/// The initial flight computed in inertial coordinates (straight, level,
/// constant speed: exact) and mapped to error coordinates at time `t`.
fn exact_initial(sc: &Scenario, t: f64) -> [f64; NX] {
    let model = sc.model();
    let a0 = sc.uav0;
    let cg = a0.flight_path.cos();
    let a = UavState {
        position: [
            a0.position[0] + a0.speed * t * a0.course.cos() * cg,
            a0.position[1] + a0.speed * t * a0.course.sin() * cg,
            a0.position[2],
        ],
        ..a0
    };
    let s = sc.ugv_speed0 * t;
    let g = UgvState {
        position: model.path.position(s),
        speed: sc.ugv_speed0,
        arc_length: s,
    };
    model.to_error(&a, &g)
}

#[test]
fn initial_trajectory_straight_is_constant() {
    let sc = Scenario::straight();
    let n = sc.steps(0.5);
    let mut x = vec![State::zeros(); n + 1];
    let mut u = vec![Input::zeros(); n];
    assert_eq!(
        rollout(&sc.model(), &sc.uav0, &sc.ugv0(), sc.dt, &mut x, &mut u),
        n
    );
    for (k, xk) in x.iter().enumerate() {
        for i in 0..NX {
            if i == state::SG {
                let s = sc.v0 * sc.dt * k as f64;
                assert!((xk[i] - s).abs() < 1e-9 * s.max(1.0));
            } else {
                assert!(
                    (xk[i] - x[0][i]).abs() < 1e-9,
                    "state {i} drifts at knot {k}"
                );
            }
        }
        let e = exact_initial(&sc, sc.dt * k as f64);
        for i in 0..NX {
            assert!((xk[i] - e[i]).abs() < 1e-8, "knot {k} state {i}");
        }
    }
    // the inputs are the level trim: the UAV is in equilibrium
    let f = sc.model().error_dynamics(
        &core::array::from_fn(|i| x[0][i]),
        &core::array::from_fn(|i| u[0][i]),
    );
    assert!(f[state::EV].abs() < 1e-12 && f[state::EGAMMA].abs() < 1e-12);
    assert_eq!(u[0][input::ROLL_RATE], 0.0);
}

/// Largest one-step gap between the RK4 step and the exact flight [m] on turn90.
fn turn_step_gap(dt: f64) -> f64 {
    let sc = Scenario::turn90();
    let model = sc.model();
    let mut x = vec![State::zeros(); 2];
    let mut u = vec![Input::zeros(); 1];
    rollout(&model, &sc.uav0, &sc.ugv0(), dt, &mut x, &mut u);
    let steps = (170.0 / dt) as usize;
    let mut worst = 0.0f64;
    for k in 0..steps {
        let t = k as f64 * dt;
        let e0 = State::from(exact_initial(&sc, t));
        let e1 = exact_initial(&sc, t + dt);
        let stepped = step(&model, &e0, &u[0], dt);
        for i in [state::EX, state::EY, state::EZ] {
            worst = worst.max((stepped[i] - e1[i]).abs());
        }
    }
    worst
}

/// Rolls the turn90 initial trajectory out at `dt` and returns its last state
/// and the largest position gap [m] to the exact flight over all knots.
fn turn_global_gap(dt: f64) -> (State, f64) {
    let sc = Scenario::turn90();
    let n = (131.0 / dt).round() as usize;
    let mut x = vec![State::zeros(); n + 1];
    let mut u = vec![Input::zeros(); n];
    rollout(&sc.model(), &sc.uav0, &sc.ugv0(), dt, &mut x, &mut u);
    let mut worst = 0.0f64;
    for (k, xk) in x.iter().enumerate() {
        let e = exact_initial(&sc, dt * k as f64);
        for i in [state::EX, state::EY, state::EZ] {
            worst = worst.max((xk[i] - e[i]).abs());
        }
    }
    (x[n], worst)
}

#[test]
fn initial_trajectory_turn90_agrees_with_inertial_flight() {
    // Per step (model.md §8): below 1e-3 m at dt = 0.1, shrinking like dt^5.
    let (g1, g2) = (turn_step_gap(0.1), turn_step_gap(0.05));
    eprintln!("turn90 step gap {g1:e} m (dt 0.1), {g2:e} m (dt 0.05)");
    assert!(g1 < 1e-3, "step gap {g1:e} m at dt = 0.1");
    let order = (g1 / g2).log2();
    assert!(
        (4.5..5.5).contains(&order),
        "local order {order} ({g1:e} -> {g2:e})"
    );
    // Over the whole horizon the per-step gaps add up (the errors are
    // kilometres long lever arms after the turn): RK4's global order.
    let ((last, e1), (_, e2)) = (turn_global_gap(0.1), turn_global_gap(0.05));
    eprintln!("turn90 global gap {e1:e} m (dt 0.1), {e2:e} m (dt 0.05)");
    assert!((e1 / e2).log2() > 3.5, "global order {}", (e1 / e2).log2());
    // at the end the errors have grown to kilometres and the course error to -90 deg
    assert!(last[state::EX].hypot(last[state::EY]) > 1500.0);
    assert!(
        (last[state::ECHI].to_degrees() + 90.0).abs() < 0.01,
        "{}",
        last[state::ECHI].to_degrees()
    );
}

#[test]
fn blended_curvature_is_exact_and_smooth() {
    let sc = Scenario::turn90();
    let p = sc.path;
    let w = p.transition;
    // heading after the full arc (and its transitions) equals the turn angle
    let before = p.heading_at(1200.0 - w);
    let after = p.heading_at(1200.0 + 35.0 * std::f64::consts::FRAC_PI_2 + w);
    assert!((after - before - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    // closed-form heading against a fine quadrature of the curvature
    let n = 20_000;
    let (a, b) = (1150.0, 1320.0);
    let h = (b - a) / n as f64;
    let chi0 = p.heading_at(a);
    // compensated (Kahan) sum, so the sum's round-off does not mask the comparison
    let (mut chi, mut carry) = (chi0, 0.0);
    let mut worst = 0.0f64;
    for k in 0..n {
        let s = a + k as f64 * h;
        // Simpson on each cell
        let k0 = p.curvature_derivatives(s).0;
        let km = p.curvature_derivatives(s + 0.5 * h).0;
        let k1 = p.curvature_derivatives(s + h).0;
        let term = h / 6.0 * (k0 + 4.0 * km + k1) - carry;
        let next = chi + term;
        carry = (next - chi) - term;
        chi = next;
        worst = worst.max((chi - p.heading_at(s + h)).abs());
    }
    assert!(worst < 1e-12, "closed form vs quadrature {worst:e}");
    // sigma, dsigma/ds and d2sigma/ds2 continuous at the transition ends
    let end = 1200.0 + 35.0 * std::f64::consts::FRAC_PI_2;
    for c in [1200.0, end] {
        for edge in [c - w / 2.0, c + w / 2.0] {
            let (l, r) = (
                p.curvature_derivatives(edge - 1e-9),
                p.curvature_derivatives(edge + 1e-9),
            );
            assert!(
                (l.0 - r.0).abs() < 1e-12 && (l.1 - r.1).abs() < 1e-9 && (l.2 - r.2).abs() < 1e-6
            );
        }
    }
    // the curvature reaches the arc's and stays within it
    assert!((p.curvature_derivatives(1200.0 + 30.0).0 - 1.0 / 35.0).abs() < 1e-15);
}

#[test]
fn path_position_matches_integrated_heading() {
    let p = Scenario::turn90().path;
    // integrate (cos chi, sin chi) finely and compare with p_G(s)
    let n = 400_000;
    let len = 2600.0;
    let h = len / n as f64;
    let (mut north, mut east) = (0.0, 0.0);
    let mut worst = 0.0f64;
    for k in 0..n {
        let s = k as f64 * h;
        let f = |s: f64| (p.heading_at(s).cos(), p.heading_at(s).sin());
        let (a, m, b) = (f(s), f(s + 0.5 * h), f(s + h));
        north += h / 6.0 * (a.0 + 4.0 * m.0 + b.0);
        east += h / 6.0 * (a.1 + 4.0 * m.1 + b.1);
        if k % 1000 == 999 {
            let q = p.position(s + h);
            worst = worst.max((q[0] - north).abs()).max((q[1] - east).abs());
        }
    }
    assert!(worst < 1e-8, "position {worst:e} m");
    // an ideal 90-degree arc would end 35 m east of its start and 1200 + 35 m north
    let end = p.position(1200.0 + 35.0 * std::f64::consts::FRAC_PI_2);
    assert!(
        (end[0] - 1235.0).abs() < 0.2 && (end[1] - 35.0).abs() < 0.2,
        "{end:?}"
    );
}

#[test]
fn inertial_map_round_trip() {
    let sc = Scenario::turn90();
    let model = sc.model();
    let mut rng = Rng(42);
    for _ in 0..50 {
        let (x, _) = random_point(&mut rng);
        let (a, g) = model.to_inertial(&x);
        let back = model.to_error(&a, &g);
        for i in 0..NX {
            assert!(
                (back[i] - x[i]).abs() < 1e-9,
                "{i}: {} vs {}",
                back[i],
                x[i]
            );
        }
    }
}

#[test]
fn course_error_is_the_same_for_courses_whole_turns_apart() {
    use std::f64::consts::{PI, TAU};
    let sc = Scenario::turn90();
    let model = sc.model();
    let mut rng = Rng(7);
    for _ in 0..50 {
        let (x, _) = random_point(&mut rng);
        let (a, g) = model.to_inertial(&x);
        for turns in [-3.0, -1.0, 1.0, 2.0] {
            let spun = UavState {
                course: a.course + turns * TAU,
                ..a
            };
            let e = model.to_error(&spun, &g);
            assert!(
                (e[state::ECHI] - x[state::ECHI]).abs() < 1e-12,
                "{turns} turns: {} vs {}",
                e[state::ECHI],
                x[state::ECHI]
            );
            assert!(e[state::ECHI].abs() <= PI);
        }
    }
    // a course of 358 deg against a road heading north is -2 deg off it
    let (mut a, g) = model.to_inertial(&[0.0, 0.0, -50.0, 0.0, 0.0, 0.0, 0.0, 18.0, 0.0]);
    a.course = 358f64.to_radians();
    let e = model.to_error(&a, &g)[state::ECHI].to_degrees();
    assert!((e + 2.0).abs() < 1e-9, "{e} deg");
}
