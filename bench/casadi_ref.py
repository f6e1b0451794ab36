#!/usr/bin/env python3
"""Independent reference: rdv's discretised optimal control problem in CasADi,
solved by IPOPT (MUMPS, adaptive barrier).

Written from the problem's definition (docs/model.md), not from rdv's code: the same scenario file, the same
RK4 step with zero-order-hold inputs and `dt`, the same weights, desired curve
(model.md §7) and, by default, initial guess (model.md §8; `--guess desired`
starts from the desired curve, as rdv's default projected start does), the constraints of model.md §5 as hard path
constraints at their knots (input constraints at 0..N-1, state constraints at
1..N), multiple shooting. When the initial state violates a state constraint
(turn90 starts above v_max) no trajectory is feasible; the state constraints
then get L1 slacks with a large weight, the standard exact-penalty way to let
IPOPT return the least violation.

Prints one JSON object: status, iterations, cost (tracking cost only),
rendezvous time, worst violation, solver time (the IPOPT call), the time
to build the problem and the options it ran with.

    python bench/casadi_ref.py scenarios/straight.toml --kaggr 0.5 [--dt 0.1]
    python bench/casadi_ref.py scenarios/straight.toml --expand --guess desired   # at its best

`--expand` expands the expression graph to SX (nlpsol's `expand`): the
derivatives are evaluated by CasADi's SX virtual machine instead of MX
calls, about 1.3x faster per IPOPT iteration here at the price of a
longer build. docs/performance.md has the options tried and their times.
"""

import argparse
import json
import math
import sys
import time
import tomllib

import casadi as ca
import numpy as np

NX, NU = 9, 4
DEG = math.pi / 180.0


def load(path, dt_override):
    with open(path, "rb") as f:
        s = tomllib.load(f)
    u, lim, w = s["uav"], s["limits"], s["wind"]
    a0, g0, man = s["uav_initial"], s["ugv"], s["manoeuvre"]
    p = dict(
        m=u["mass_kg"], S=u["wing_area_m2"], cd0=u["drag_zero_lift"],
        kdl=u["drag_induced"], rho=u["air_density_kg_m3"], g=u["gravity_m_s2"],
        vmin=lim["airspeed_min_m_s"], vmax=lim["airspeed_max_m_s"],
        nmin=lim["load_factor_min"], nmax=lim["load_factor_max"],
        gmin=lim["flight_path_min_deg"] * DEG, gmax=lim["flight_path_max_deg"] * DEG,
        tmax=lim["thrust_max_n"], phimax=lim["roll_max_deg"] * DEG,
        u2max=lim["roll_rate_max_deg_s"] * DEG, u3max=lim["lift_coefficient_max"],
        amax=lim["ugv_accel_max_m_s2"], zscale=lim["ground_scale_m"],
        ebx=lim["dock_x_m"], eby=lim["dock_y_m"], ebz=lim["dock_z_m"],
        ebchi=lim["dock_course_deg"] * DEG,
        wind=(w["north_m_s"], w["east_m_s"], w["down_m_s"]),
        uav0=(a0["north_m"], a0["east_m"], a0["down_m"], a0["ground_speed_m_s"],
              a0["flight_path_deg"] * DEG, a0["course_deg"] * DEG, a0["roll_deg"] * DEG),
        ugv0=(g0["start_north_m"], g0["start_east_m"], g0["heading_deg"] * DEG,
              g0["speed_m_s"]),
        width=g0["curvature_transition_m"],
        t_m=man["start_time_s"], s_f=man["descent_distance_max_m"],
        v0=man["cruise_speed_m_s"], v_f=man["final_speed_m_s"],
    )
    # UGV path: (curvature, length) per segment (model.md §3)
    segs = []
    for seg in g0["path"]:
        if seg["type"] == "straight":
            segs.append((0.0, seg["length_m"]))
        else:
            r, ang = seg["radius_m"], seg["angle_deg"] * DEG
            segs.append((math.copysign(1.0 / r, ang), r * abs(ang)))
    p["segments"] = segs
    grid = s["grid"]
    p["dt"] = dt_override if dt_override else grid["dt_s"]
    p["t_tail"] = grid.get("tail_s", 20.0)
    p["horizon"] = grid.get("horizon_s")
    wt = s["weights"]
    p["Q"], p["R"], p["P1"] = (np.array(wt[k], dtype=float) for k in ("q", "r", "p1"))
    return p


class Path:
    """Curvature with smootherstep blends centred on segment boundaries, and
    its closed-form heading integral (model.md §3)."""

    def __init__(self, p):
        self.chi0 = p["ugv0"][2]
        self.w = p["width"]
        self.k0 = p["segments"][0][0]
        self.jumps = []  # (boundary, curvature change)
        c, prev = 0.0, self.k0
        for k, length in p["segments"]:
            if c > 0.0 and k != prev:
                self.jumps.append((c, k - prev))
            c += length
            prev = k

    def _xi(self, s, c, lib):
        xi = (s - c) / self.w + 0.5
        if lib is ca:
            return ca.fmin(ca.fmax(xi, 0.0), 1.0), xi
        return min(max(xi, 0.0), 1.0), xi

    def curvature(self, s, lib=ca):
        out = self.k0
        for c, dk in self.jumps:
            xi, _ = self._xi(s, c, lib)
            out = out + dk * (6 * xi**5 - 15 * xi**4 + 10 * xi**3)
        return out

    def heading(self, s, lib=ca):
        out = self.chi0 + self.k0 * s
        for c, dk in self.jumps:
            xi, raw = self._xi(s, c, lib)
            inside = self.w * (xi**6 - 3 * xi**5 + 2.5 * xi**4)
            integral = ca.if_else(raw >= 1.0, s - c, inside) if lib is ca else (
                s - c if raw >= 1.0 else inside)
            out = out + dk * integral
        return out


def airspeed_and_crab(p, V, chi, gam, lib=ca):
    """Wind triangle (model.md §2): airspeed and crab angle chi - psi."""
    wx, wy, wz = p["wind"]
    vw2 = wx * wx + wy * wy + wz * wz
    along = wx * lib.cos(chi) * lib.cos(gam) + wy * lib.sin(chi) * lib.cos(gam) - wz * lib.sin(gam)
    va = lib.sqrt(V * V - 2 * V * along + vw2)
    gam_a = lib.asin((V * lib.sin(gam) + wz) / va)
    crab = lib.asin((-wx * lib.sin(chi) + wy * lib.cos(chi)) / (va * lib.cos(gam_a)))
    return va, crab


def dynamics(p, path):
    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u", NU)
    ex, ey, ez, ev, eg, ec, ep, vg, sg = (x[i] for i in range(NX))
    u1, u2, u3, u4 = (u[i] for i in range(NU))
    sig = path.curvature(sg)
    V = ev + vg
    va, crab = airspeed_and_crab(p, V, ec + path.heading(sg), eg)
    qs = 0.5 * p["rho"] * va**2 * p["S"]
    L, D = qs * u3, qs * (p["cd0"] + p["kdl"] * u3**2)
    m, g = p["m"], p["g"]
    f = ca.vertcat(
        V * ca.cos(ec) * ca.cos(eg) - (1 - sig * ey) * vg,
        V * ca.sin(ec) * ca.cos(eg) - sig * ex * vg,
        -V * ca.sin(eg),
        (u1 - D) / m - g * ca.sin(eg) - u4,
        (L * ca.cos(ep) / m - g * ca.cos(eg)) / V,
        L * ca.sin(ep) * ca.cos(crab) / (m * V * ca.cos(eg)) - sig * vg,
        u2,
        u4,
        vg,
    )
    dt = p["dt"]
    fc = ca.Function("f", [x, u], [f])
    k1 = fc(x, u)
    k2 = fc(x + 0.5 * dt * k1, u)
    k3 = fc(x + 0.5 * dt * k2, u)
    k4 = fc(x + dt * k3, u)
    step = ca.Function("F", [x, u], [x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    # constraints (model.md §5), scaled by their ranges: c <= 0
    def two(q, lo, hi):
        return [(lo - q) / (hi - lo), (q - hi) / (hi - lo)]
    n_lf = L / (m * g)
    alat = vg**2 * sig
    c_input = ca.vertcat(
        *two(n_lf, p["nmin"], p["nmax"]),
        *two(u1, 0.0, p["tmax"]),
        *two(u2, -p["u2max"], p["u2max"]),
        *two(u3, -p["u3max"], p["u3max"]),
        (u4**2 + alat**2) / p["amax"] ** 2 - 1.0,
    )
    r = (ex / p["ebx"]) ** 2 + (ey / p["eby"]) ** 2 + (ez / p["ebz"]) ** 2
    c_state = ca.vertcat(
        *two(va, p["vmin"], p["vmax"]),
        *two(eg, p["gmin"], p["gmax"]),
        *two(ep, -p["phimax"], p["phimax"]),
        ez / p["zscale"],
        (ec / p["ebchi"]) ** 2 - (1 + r) ** 2,
    )
    ci = ca.Function("ci", [x, u], [c_input])
    cs = ca.Function("cs", [x], [c_state])
    # the same constraints as physical excesses (> 0: violated), named as rdv names them
    def excess(q, lo, hi):
        return [lo - q, q - hi]
    phys_in = ca.vertcat(
        *excess(n_lf, p["nmin"], p["nmax"]),
        *excess(u1, 0.0, p["tmax"]),
        *excess(u2, -p["u2max"], p["u2max"]),
        *excess(u3, -p["u3max"], p["u3max"]),
        ca.sqrt(u4**2 + alat**2) - p["amax"],
    )
    phys_st = ca.vertcat(
        *excess(va, p["vmin"], p["vmax"]),
        *excess(eg, p["gmin"], p["gmax"]),
        *excess(ep, -p["phimax"], p["phimax"]),
        ez,
        ca.fabs(ec) - p["ebchi"] * (1 + r),
    )
    physical = (ca.Function("pi", [x, u], [phys_in]), ca.Function("ps", [x], [phys_st]))
    return step, ci, cs, physical


NAMES_INPUT = ["load_factor_min", "load_factor_max", "thrust_min", "thrust_max",
               "roll_rate_min", "roll_rate_max", "lift_coefficient_min",
               "lift_coefficient_max", "friction_circle"]
NAMES_STATE = ["airspeed_min", "airspeed_max", "flight_path_min", "flight_path_max",
               "roll_min", "roll_max", "ground", "docking_alignment"]


def trim(p, va):
    """Level-flight trim at airspeed va: (thrust, lift coefficient)."""
    cl = 2 * p["m"] * p["g"] / (p["rho"] * p["S"] * va**2)
    return 0.5 * p["rho"] * va**2 * p["S"] * (p["cd0"] + p["kdl"] * cl**2), cl


def desired(p, path, k_aggr):
    """Desired state and input per knot (model.md §7) and the predicted T_r,d."""
    z0, s_f, v0, v_f, t_m = p["uav0"][2], p["s_f"], p["v0"], p["v_f"], p["t_m"]
    m, g, rho, S = p["m"], p["g"], p["rho"], p["S"]
    gam0 = math.asin(z0 / s_f)
    q = rho * S * p["vmax"] ** 2 / (2 * m * g)
    gam1 = -q * (p["cd0"] + p["kdl"] * (1 / q) ** 2)
    gd = k_aggr * gam1 + (1 - k_aggr) * gam0
    s_r = z0 / math.sin(gd)
    a = (v_f - v0) / s_r
    t_rd = s_r * math.log(v_f / v0) / (v_f - v0)
    if p["horizon"] is not None:
        T = p["horizon"]
    else:
        T = t_m + t_rd + p["t_tail"]
    dt = p["dt"]
    n = math.ceil(T / dt - 1e-9)
    xd = np.zeros((n + 1, NX))
    ud = np.zeros((n + 1, NU))
    for k in range(n + 1):
        t = k * dt
        if t < t_m:
            sig, vd, zd = 0.0, v0, z0
        elif t <= t_m + t_rd:
            sig = v0 / a * (math.exp(a * (t - t_m)) - 1)
            vd, zd = v0 + (v_f - v0) * sig / s_r, z0 - sig * math.sin(gd)
        else:
            sig, vd, zd = s_r + v_f * (t - t_m - t_rd), v_f, 0.0
        sd = v0 * min(t, t_m) + sig
        xd[k, 2], xd[k, 7], xd[k, 8] = zd, vd, sd
        va, _ = airspeed_and_crab(p, vd, path.heading(sd, lib=math), 0.0, lib=math)
        ud[k, 0], ud[k, 2] = trim(p, va)
    return xd, ud, n, t_rd


def initial(p, path, step, n):
    """model.md §8: straight and level at z0 and v0, rolled out under the trim."""
    n0, e0, d0, v, gam, chi, phi = p["uav0"]
    gn, ge, hg, vg = p["ugv0"]
    c, s = math.cos(hg), math.sin(hg)
    dn, de = n0 - gn, e0 - ge
    x0 = np.array([c * dn + s * de, -s * dn + c * de, d0, v - vg, gam, chi - hg, phi, vg, 0.0])
    va, _ = airspeed_and_crab(p, v, chi, 0.0, lib=math)
    t1, cl = trim(p, va)
    u0 = np.array([t1, 0.0, cl, 0.0])
    xs = np.zeros((n + 1, NX))
    xs[0] = x0
    roll = step.mapaccum(n)
    xs[1:] = np.array(roll(x0, np.tile(u0, (n, 1)).T)).T
    return x0, u0, xs


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--kaggr", type=float, default=0.5)
    ap.add_argument("--dt", type=float)
    ap.add_argument("--max-iter", type=int, default=3000)
    ap.add_argument("--tol", type=float, default=1e-8)
    ap.add_argument("--timings", action="store_true", help="print IPOPT's time per function to stderr")
    ap.add_argument("--expand", action="store_true",
                    help="expand the expression graph to SX before solving (nlpsol's expand option)")
    ap.add_argument("--mu-strategy", choices=["adaptive", "monotone"], default="adaptive",
                    help="IPOPT's barrier update")
    ap.add_argument("--mu-init", type=float, default=0.1, help="IPOPT's initial barrier parameter")
    ap.add_argument("--guess", choices=["straight", "desired"], default="straight",
                    help="initial guess: the straight flight of model.md §8 or the desired curve")
    ap.add_argument("--penalty", type=float, default=1e3,
                    help="weight of the L1 slacks when the start is infeasible")
    args = ap.parse_args()
    t_build = time.perf_counter()
    p = load(args.scenario, args.dt)
    path = Path(p)
    step, ci, cs, (pi, ps) = dynamics(p, path)
    xd, ud, n, t_rd = desired(p, path, args.kaggr)
    x0, u0, xs = initial(p, path, step, n)
    forced = bool(np.any(np.array(cs(x0)).ravel() > 0))

    X = ca.MX.sym("X", NX, n + 1)
    U = ca.MX.sym("U", NU, n)
    dt = p["dt"]
    Q, R, P1 = (ca.DM(v) for v in (p["Q"], p["R"], p["P1"]))
    dX = X[:, :n] - ca.DM(xd[:n].T)
    dU = U - ca.DM(ud[:n].T)
    dN = X[:, n] - ca.DM(xd[n])
    cost = 0.5 * dt * (ca.sum2(ca.mtimes(Q.T, dX**2)) + ca.sum2(ca.mtimes(R.T, dU**2)))
    cost = cost + 0.5 * ca.dot(P1, dN**2)
    gaps = step.map(n)(X[:, :n], U) - X[:, 1:]
    cin = ci.map(n)(X[:, :n], U)
    cst = cs.map(n)(X[:, 1:])
    nci, ncs = cin.shape[0], cst.shape[0]
    variables = [ca.vec(X), ca.vec(U)]
    objective = cost
    if forced:
        Sl = ca.MX.sym("S", ncs, n)
        variables.append(ca.vec(Sl))
        cst = cst - Sl
        objective = objective + args.penalty * dt * ca.sum1(ca.sum2(Sl))
    z = ca.vertcat(*variables)
    g = ca.vertcat(ca.vec(gaps), ca.vec(cin), ca.vec(cst))
    nz = z.shape[0]
    lbz = -np.inf * np.ones(nz)
    ubz = np.inf * np.ones(nz)
    lbz[:NX], ubz[:NX] = x0, x0  # x_0 is given
    if forced:
        lbz[NX * (n + 1) + NU * n:] = 0.0
    lbg = np.concatenate([np.zeros(NX * n), -np.inf * np.ones((nci + ncs) * n)])
    ubg = np.zeros(NX * n + (nci + ncs) * n)
    if args.guess == "desired":
        # the desired curve (model.md §7), x_0 the given initial state
        xs = xd.copy()
        xs[0] = x0
        guess = [xs.T.ravel(order="F"), ud[:n].ravel()]
    else:
        guess = [xs.T.ravel(order="F"), np.tile(u0, n)]
    if forced:
        viol = np.maximum(np.array(cs.map(n)(xs[1:].T)), 0.0)
        guess.append(viol.ravel(order="F"))
    z0 = np.concatenate(guess)
    solver = ca.nlpsol("ipopt", "ipopt", {"x": z, "f": objective, "g": g}, {
        "ipopt.linear_solver": "mumps",
        "ipopt.mu_strategy": args.mu_strategy,
        "ipopt.mu_init": args.mu_init,
        "ipopt.tol": args.tol,
        "ipopt.max_iter": args.max_iter,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
        "expand": args.expand,
    })
    t_build = time.perf_counter() - t_build
    t0 = time.perf_counter()
    sol = solver(x0=z0, lbx=lbz, ubx=ubz, lbg=lbg, ubg=ubg)
    t_solve = time.perf_counter() - t0
    stats = solver.stats()
    if args.timings:
        print({k: v for k, v in stats.items() if k.startswith("t_wall")}, file=sys.stderr)
    zs = np.array(sol["x"]).ravel()
    Xs = zs[: NX * (n + 1)].reshape((n + 1, NX))
    Us = zs[NX * (n + 1): NX * (n + 1) + NU * n].reshape((n, NU))
    tracking = float(ca.Function("c", [X, U], [cost])(Xs.T, Us.T))
    worst_in = float(np.max(np.array(ci.map(n)(Xs[:n].T, Us.T))))
    worst_st = float(np.max(np.array(cs.map(n)(Xs[1:].T))))
    ex_in = np.max(np.array(pi.map(n)(Xs[:n].T, Us.T)), axis=1)
    ex_st = np.max(np.array(ps.map(n)(Xs[1:].T)), axis=1)
    max_violation = {name: max(float(v), 0.0) for name, v in
                     zip(NAMES_INPUT + NAMES_STATE, list(ex_in) + list(ex_st))}
    # rendezvous (model.md §7): first e_z >= -0.1 m after t_m, interpolated
    t = np.arange(n + 1) * dt
    rv = None
    for k in range(1, n + 1):
        if t[k] > p["t_m"] and Xs[k, 2] >= -0.1:
            z_a, z_b = Xs[k - 1, 2], Xs[k, 2]
            frac = 0.0 if z_b == z_a else (-0.1 - z_a) / (z_b - z_a)
            rv = t[k - 1] + min(max(frac, 0.0), 1.0) * dt - p["t_m"]
            break
    json.dump({
        "solver": "casadi-ipopt",
        "casadi": ca.__version__,
        "status": stats["return_status"],
        "success": bool(stats["success"]),
        "iterations": int(stats["iter_count"]),
        "cost": tracking,
        "rendezvous_time_s": rv,
        "predicted_rendezvous_time_s": t_rd,
        "worst_scaled_violation": max(worst_in, worst_st, 0.0),
        "max_violation": max_violation,
        "slacks": forced,
        "knots": n + 1,
        "solve_time_s": t_solve,
        "build_time_s": t_build,
        "options": {"expand": args.expand, "guess": args.guess, "mu_strategy": args.mu_strategy,
                    "mu_init": args.mu_init, "tol": args.tol},
    }, sys.stdout)
    print()


if __name__ == "__main__":
    main()
