#!/usr/bin/env python3
"""Campaign throughput and memory (docs/campaign.md): runs one campaign on
1 job and on J jobs, one after the other in the same run, and prints the
episodes per second per core, the speed-up, and each run's peak resident
memory (from /usr/bin/time's maximum RSS). The two tables must be the same
bits but for the wall-clock columns, which the script checks.

    python bench/campaign.py [--rdv target/release/rdv] [--scenario F]
        [--dispersions F] [--episodes 16] [--seed 1] [--jobs 2]
"""

import argparse
import csv
import re
import subprocess
import sys
import tempfile
import time

TIMING = {"replan_median_s", "replan_max_s", "wall_time_s"}


def rows(path):
    with open(path, newline="") as f:
        r = list(csv.DictReader(f))
    return [{k: v for k, v in row.items() if k not in TIMING} for row in r]


def run(rdv, args, out_dir):
    cmd = ["/usr/bin/time", "-v", rdv, "campaign", *args, "--out-dir", out_dir, "--keep-logs", "none", "--quiet"]
    start = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({p.returncode}): {p.stderr}")
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr)
    return wall, int(rss.group(1)) / 1024 if rss else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rdv", default="target/release/rdv")
    ap.add_argument("--scenario")
    ap.add_argument("--dispersions")
    ap.add_argument("--episodes", type=int, default=16)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args()
    common = ["--episodes", str(a.episodes), "--seed", str(a.seed)]
    if a.scenario:
        common += ["--scenario", a.scenario]
    if a.dispersions:
        common += ["--dispersions", a.dispersions]
    with tempfile.TemporaryDirectory() as d:
        results = {}
        for jobs in (1, a.jobs):
            results[jobs] = run(a.rdv, common + ["--jobs", str(jobs)], f"{d}/j{jobs}")
        same = rows(f"{d}/j1/episodes.csv") == rows(f"{d}/j{a.jobs}/episodes.csv")
    print(f"{a.episodes} episodes, seed {a.seed}; tables equal but for wall-clock columns: {same}")
    print("| jobs | wall s | episodes/s | episodes/s per core | speed-up | peak RSS MiB |")
    print("|---|---|---|---|---|---|")
    base = results[1][0]
    for jobs, (wall, rss) in results.items():
        rate = a.episodes / wall
        print(f"| {jobs} | {wall:.1f} | {rate:.3f} | {rate / jobs:.3f} | {base / wall:.2f} | {rss:.0f} |")
    if not same:
        sys.exit("the tables differ")


if __name__ == "__main__":
    main()
