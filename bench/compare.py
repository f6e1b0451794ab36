#!/usr/bin/env python3
"""rdv against CasADi + IPOPT on the same discretised problem, in one run.

For every row (scenario, k_aggr, dt) it runs `rdv solve` and
`bench/casadi_ref.py` as separate processes on this machine, one after the
other, and prints a table: solver time (the solver call only), iterations,
cost, rendezvous time, worst violation, peak resident memory, and the time
ratios CasADi / rdv. rdv's times are the median of `--repeat` runs (5;
fastest and slowest in brackets: this machine's speed wanders), which must
all give the same solution to the last bit; IPOPT's are one run (a turn90
solve takes many minutes). rdv runs on one thread for the ratios and again
on two (`--threads 2`, its per-knot work on both cores; the same solution
to the last bit, which the script checks), with the ratio against two
threads too: IPOPT's process uses more than one core (its CPU time over
its wall-clock time is printed).

CasADi runs in two variants (`--variants`), each IPOPT with MUMPS and the
adaptive barrier at the same tolerance:

- `mx`: the expression graph as built (MX), from the straight flight of
  model.md §8, as `bench/casadi_ref.py` ran before 2026-12-18;
- `sx`: at its best, the graph expanded to SX (`expand`) and started from
  the desired curve (the fastest options found on straight `k_aggr =
  0.5`, within the noise of monotone's, docs/performance.md).

The ratios are against the faster of the variants run. The two
implementations agreeing (cost within 1 %, rendezvous within 0.5 s) is
also a correctness check of rdv; a row that does not is flagged.

Then the scaling of rdv's solve time with the number of knots (dt 0.2, 0.1,
0.05, 0.025 on the straight scenario, k_aggr 0.5) with the fitted exponent.
It runs in rounds (`--scaling-rounds`, 5), each solving once at every dt,
so that the machine's drift within a run moves all four alike; the
exponent is fitted per round and its median and range over the rounds are
printed, with the exponent of the medians.

    python bench/compare.py                   # straight k 0, 0.5, 1 at dt 0.1 and 0.05
    python bench/compare.py --turn90          # and turn90 k 0.5 at dt 0.1 (minutes for IPOPT)
    python bench/compare.py --turn90 --all-k  # turn90 k 0, 0.25, 0.5, 0.75, 1 (hours for IPOPT's mx)
    python bench/compare.py --quick           # straight at dt 0.1 only
    python bench/compare.py --scaling-only    # the scaling rounds alone
    python bench/compare.py --json out.json

Needs the release `rdv` (cargo build --release) and bench/requirements.txt.
"""

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = {"straight": ROOT / "scenarios/straight.toml", "turn90": ROOT / "scenarios/turn90.toml"}


def rdv_row(rdv, scenario, k, dt, tmp, threads=1, repeat=1):
    """`rdv solve` `repeat` times: median times (and the spread of the solve
    time), the largest peak RSS; every run must give the same solution."""
    summary = tmp / "summary.json"
    cmd = [rdv, "solve", "--scenario", SCENARIOS[scenario], "--kaggr", str(k), "--dt", str(dt),
           "--threads", str(threads), "--quiet", "--out", tmp / "log.mcap", "--summary-json", summary]
    runs = []
    for _ in range(repeat):
        _, wall, rss, _ = timed(cmd)
        runs.append((json.loads(summary.read_text()), wall, rss))
    s = runs[0][0]
    for other, _, _ in runs[1:]:
        if (other["cost"], other["iterations"]) != (s["cost"], s["iterations"]):
            sys.exit(f"{scenario} k={k} dt={dt}: rdv runs differ ({other['cost']!r} against {s['cost']!r})")
    solve = sorted(r[0]["solve_time_s"] for r in runs)
    worst = max(s["max_violation"].items(), key=lambda kv: kv[1])
    return dict(solve=statistics.median(solve), solve_min=solve[0], solve_max=solve[-1],
                process=statistics.median(r[1] for r in runs), iterations=s["iterations"], cost=s["cost"],
                rendezvous=s["rendezvous_time_s"], worst=worst, rss=max(r[2] for r in runs),
                status=s["status"], knots=s["knots"], workspace=s["workspace_bytes"], runs=len(runs))


# casadi_ref.py's options for each variant (see the module's docstring)
VARIANTS = {"mx": [], "sx": ["--expand", "--guess", "desired"]}


def casadi_row(python, scenario, k, dt, variant):
    cmd = [python, ROOT / "bench/casadi_ref.py", SCENARIOS[scenario], "--kaggr", str(k),
           "--dt", str(dt), *VARIANTS[variant]]
    out, wall, rss, cpu = timed(cmd)
    s = json.loads(out.decode().strip().splitlines()[-1])
    worst = max(s["max_violation"].items(), key=lambda kv: kv[1])
    return dict(solve=s["solve_time_s"], process=wall, iterations=s["iterations"], cost=s["cost"],
                rendezvous=s["rendezvous_time_s"], worst=worst, rss=rss, status=s["status"],
                knots=s["knots"], cores=cpu / wall)


def timed(cmd):
    """Runs `cmd` and returns (stdout, wall seconds, peak RSS MiB, user and
    system CPU seconds) of that process."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([str(c) for c in cmd], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    out = proc.stdout.read()
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    code = os.waitstatus_to_exitcode(status)
    if code not in (0, 3):  # rdv: 3 = solved, not converged
        sys.exit(f"{' '.join(map(str, cmd))} failed ({code}):\n{err.decode()}")
    return out, wall, usage.ru_maxrss / 1024.0, usage.ru_utime + usage.ru_stime


def spread(r):
    """Median solve time with the fastest and slowest run."""
    return f"{r['solve']:.3f} [{r['solve_min']:.3f}, {r['solve_max']:.3f}]"


def fmt_worst(w):
    name, v = w
    return "none" if v <= 0 else f"{name} {v:.3g}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rdv", default=str(ROOT / "target/release/rdv"))
    ap.add_argument("--python", default=sys.executable, help="Python with casadi")
    ap.add_argument("--turn90", action="store_true")
    ap.add_argument("--all-k", action="store_true", help="turn90 at k 0, 0.25, 0.5, 0.75, 1 (with --turn90)")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-casadi", action="store_true", help="rdv rows and scaling only")
    ap.add_argument("--variants", default="mx,sx", help="CasADi variants, comma-separated: mx, sx")
    ap.add_argument("--json", help="also write the rows to this file")
    ap.add_argument("--repeat", type=int, default=5, help="rdv runs per row (median reported)")
    ap.add_argument("--scaling-rounds", type=int, default=5,
                    help="rounds of the scaling, each one solve at every dt")
    ap.add_argument("--scaling-only", action="store_true", help="the scaling alone, no table rows")
    args = ap.parse_args()
    if args.repeat < 1 or args.scaling_rounds < 2:
        sys.exit(f"--repeat must be at least 1 (got {args.repeat}),"
                 f" --scaling-rounds at least 2 (got {args.scaling_rounds})")
    variants = [] if args.no_casadi else args.variants.split(",")
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        sys.exit(f"--variants: unknown {unknown}; allowed: {', '.join(VARIANTS)}")
    rows = [("straight", k, 0.1) for k in (0.0, 0.5, 1.0)]
    if not args.quick:
        rows += [("straight", k, 0.05) for k in (0.0, 0.5, 1.0)]
    if args.turn90:
        rows += [("turn90", k, 0.1) for k in ((0.0, 0.25, 0.5, 0.75, 1.0) if args.all_k else (0.5,))]
    if args.scaling_only:
        rows, variants = [], []
    results = []
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for scenario, k, dt in rows:
            r = rdv_row(args.rdv, scenario, k, dt, tmp, repeat=args.repeat)
            r2 = rdv_row(args.rdv, scenario, k, dt, tmp, threads=2, repeat=args.repeat)
            if (r2["cost"], r2["iterations"]) != (r["cost"], r["iterations"]):
                sys.exit(f"{scenario} k={k} dt={dt}: rdv on 2 threads differs from 1 thread")
            c = {v: casadi_row(args.python, scenario, k, dt, v) for v in variants}
            results.append(dict(scenario=scenario, kaggr=k, dt=dt, rdv=r, rdv_threads2=r2, casadi=c))
            print(f"  {scenario} k={k} dt={dt}: rdv {r['solve']:.3f} s"
                  + "".join(f", CasADi {v} {c[v]['solve']:.2f} s" for v in variants), file=sys.stderr)
        scaling = scaling_rounds(args.rdv, tmp, args.scaling_rounds)

    if results:
        print(f"rdv on 1 thread (the ratios) and on 2 (rdv 2t), median of {args.repeat} runs"
              " [fastest, slowest]; IPOPT as CasADi runs it, one run per variant; the ratios, cost and"
              " rendezvous differences and IPOPT's details against the faster variant (IPOPT cores: its"
              " process's CPU time over its wall-clock time)")
        print()
        head = ("| scenario | k_aggr | dt | knots | rdv solve [s] | rdv 2t [s] | rdv its | rdv cost"
                " | rdv T_r [s] | rdv worst violation | rdv RSS [MiB]")
        for v in variants:
            head += f" | IPOPT {v} solve [s] | IPOPT {v} its"
        if variants:
            head += (" | faster | IPOPT cost | IPOPT T_r [s] | IPOPT worst violation | IPOPT RSS [MiB] | IPOPT cores"
                     " | ratio solve | ratio 2t | cost diff | T_r diff [s]")
        print(head + " |")
        print("|" + "---|" * head.count("|"))
        for row in results:
            r, r2 = row["rdv"], row["rdv_threads2"]
            line = (f"| {row['scenario']} | {row['kaggr']} | {row['dt']} | {r['knots']} | {spread(r)}"
                    f" | {spread(r2)} | {r['iterations']} | {r['cost']:.4f} | {r['rendezvous']:.3f}"
                    f" | {fmt_worst(r['worst'])} | {r['rss']:.1f}")
            for v in variants:
                c = row["casadi"][v]
                line += f" | {c['solve']:.2f} | {c['iterations']}"
            if variants:
                v = min(variants, key=lambda v: row["casadi"][v]["solve"])
                c = row["casadi"][v]
                dc = (r["cost"] - c["cost"]) / c["cost"]
                dtr = (r["rendezvous"] - c["rendezvous"]) if c["rendezvous"] is not None else math.nan
                flag = "" if abs(dc) <= 0.01 and abs(dtr) <= 0.5 else " (disagree)"
                line += (f" | {v} | {c['cost']:.4f} | {c['rendezvous']:.3f} | {fmt_worst(c['worst'])}"
                         f" | {c['rss']:.1f} | {c['cores']:.1f} | {c['solve'] / r['solve']:.0f}x"
                         f" | {c['solve'] / r2['solve']:.0f}x | {100 * dc:+.3f} %{flag} | {dtr:+.3f}")
            print(line + " |")

    print()
    print(f"rdv scaling (straight, k_aggr 0.5, 1 thread): solve time against knots,"
          f" median of {args.scaling_rounds} rounds [fastest, slowest]")
    print()
    print("| dt | knots | iterations | solve [s] | per knot and iteration [us] | workspace [B/knot] | RSS [MiB] |")
    print("|---|---|---|---|---|---|---|")
    for s in scaling:
        per = 1e6 * s["solve"] / (s["knots"] * max(s["iterations"], 1))
        print(f"| {s['dt']} | {s['knots']} | {s['iterations']} | {spread(s)} | {per:.2f}"
              f" | {s['workspace'] // s['knots']} | {s['rss']:.1f} |")
    fit = exponents(scaling)
    print(f"fitted exponent, solve time ~ knots^e: e = {fit['median']:.2f} (median of the rounds'"
          f" fits; {fit['min']:.2f} to {fit['max']:.2f}), {fit['of_medians']:.2f} from the medians;"
          f" time per iteration: {fit['per_iteration']:.2f} from the medians")
    if args.json:
        Path(args.json).write_text(json.dumps(dict(rows=results, scaling=scaling, exponent=fit), indent=1))


def scaling_rounds(rdv, tmp, rounds):
    """Straight k_aggr 0.5 at each dt once a round, `rounds` times: per dt
    the median solve (and its spread) and every round's solve time, which
    `exponents` fits per round."""
    dts = (0.2, 0.1, 0.05, 0.025)
    runs = {dt: [] for dt in dts}
    for _ in range(rounds):
        for dt in dts:
            runs[dt].append(rdv_row(rdv, "straight", 0.5, dt, tmp))
    out = []
    for dt in dts:
        first = runs[dt][0]
        if any((r["cost"], r["iterations"]) != (first["cost"], first["iterations"]) for r in runs[dt]):
            sys.exit(f"straight k=0.5 dt={dt}: rdv runs differ")
        solves = [r["solve"] for r in runs[dt]]
        out.append(dict(first, dt=dt, solve=statistics.median(solves), solve_min=min(solves),
                        solve_max=max(solves), rss=max(r["rss"] for r in runs[dt]), rounds=solves))
    return out


def slope(a, b):
    """Least-squares slope of b against a."""
    ma, mb = sum(a) / len(a), sum(b) / len(b)
    return sum((p - ma) * (q - mb) for p, q in zip(a, b)) / sum((p - ma) ** 2 for p in a)


def exponents(scaling):
    """The exponent of solve time in knots: fitted per round (median, range),
    from the medians, and of the time per iteration from the medians."""
    xs = [math.log(s["knots"]) for s in scaling]
    per_round = [slope(xs, [math.log(s["rounds"][i]) for s in scaling])
                 for i in range(len(scaling[0]["rounds"]))]
    return dict(median=statistics.median(per_round), min=min(per_round), max=max(per_round),
                rounds=per_round, of_medians=slope(xs, [math.log(s["solve"]) for s in scaling]),
                per_iteration=slope(xs, [math.log(s["solve"] / max(s["iterations"], 1))
                                         for s in scaling]))


if __name__ == "__main__":
    main()
