#!/usr/bin/env python3
"""Closed-loop landing statistics over seeds (docs/simulation.md): runs
`rdv simulate` once per seed and replanning mode and prints, per mode, the
outcomes, the touchdown errors and the replans' solve times.

    python bench/closed_loop.py [--rdv target/release/rdv] [--scenario F]
        [--kaggr 0.5] [--turbulence light] [--seeds 1-20]
        [--modes real_time,off,full] [--jobs 1] [--threads 1]

The outcomes and errors are deterministic (the same for any --jobs); the
solve times are wall clock and depend on the machine and its load (run with
--jobs 1 for times).
"""

import argparse
import concurrent.futures
import json
import math
import statistics
import subprocess
import sys
import tempfile

FLAGS = {"real_time": [], "off": ["--no-replan"], "full": ["--full-replan"]}


def seeds(spec):
    lo, _, hi = spec.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def run(args, mode, seed):
    with tempfile.TemporaryDirectory() as d:
        cmd = [args.rdv, "simulate", "--kaggr", str(args.kaggr), "--turbulence", args.turbulence,
               "--seed", str(seed), "--threads", str(args.threads), "--out", f"{d}/run.mcap",
               "--summary-json", "-", *FLAGS[mode]]
        if args.scenario:
            cmd += ["--scenario", args.scenario]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode not in (0, 3):
            sys.exit(f"{' '.join(cmd)} exited {p.returncode}: {p.stderr}")
        return json.loads(p.stdout)


def report(mode, runs):
    outcomes = {}
    for s in runs.values():
        outcomes[s["outcome"]] = outcomes.get(s["outcome"], 0) + 1
    td = [(seed, s["touchdown"]) for seed, s in runs.items() if s["touchdown"]]
    pos = [(math.hypot(t["e_x_m"], t["e_y_m"]), seed) for seed, t in td]
    times = [s["replans"]["solve_time_s"] for s in runs.values() if s["replans"]["count"]]
    print(f"== {mode}: " + ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items())))
    if pos:
        worst, seed = max(pos)
        print(f"   touchdown position error |(e_x, e_y)|: median {statistics.median(p for p, _ in pos):.3f} m,"
              f" worst {worst:.3f} m (seed {seed})")
        for key, unit in (("e_v_mps", "m/s"), ("e_chi_deg", "deg"), ("sink_rate_mps", "m/s")):
            print(f"   worst |{key}|: {max(abs(t[key]) for _, t in td):.3f} {unit}")
    for seed, s in runs.items():
        if s["outcome"] != "landed":
            print(f"   seed {seed}: {s['outcome']}: {s['reason']}")
    if times:
        ms = lambda k: 1e3 * max(t[k] for t in times)
        print(f"   replan solve time over all flights: median of medians "
              f"{1e3 * statistics.median(t['median'] for t in times):.1f} ms, worst p99 {ms('p99'):.1f} ms,"
              f" max {ms('max'):.1f} ms")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rdv", default="target/release/rdv")
    ap.add_argument("--scenario")
    ap.add_argument("--kaggr", type=float, default=0.5)
    ap.add_argument("--turbulence", default="light")
    ap.add_argument("--seeds", default="1-20")
    ap.add_argument("--modes", default="real_time,off,full")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--threads", type=int, default=1, help="solver threads per flight (default 1)")
    args = ap.parse_args()
    for mode in args.modes.split(","):
        if mode not in FLAGS:
            sys.exit(f"--modes: {mode!r} is invalid: allowed {', '.join(FLAGS)}")
        with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
            ss = seeds(args.seeds)
            runs = dict(zip(ss, pool.map(lambda s: run(args, mode, s), ss)))
        report(mode, {k: runs[k] for k in ss})


if __name__ == "__main__":
    main()
