#!/usr/bin/env python3
"""The certificate table of docs/cli.md: `rdv certify --polish` on the paper's
two scenarios at k_aggr 0, 0.25, 0.5, 0.75 and 1, one command after the
other (the times are this machine's, indicative), printed as Markdown.

    python3 bench/certify_table.py [--rdv target/debug/rdv] [--k 0 0.5]
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def second_order(cert):
    so = cert.get("second_order")
    if so is None:
        return "-"
    if so.get("passed"):
        return f"passed (delta {so['delta']:.0e})"
    inertia = so.get("inertia")
    if inertia is not None:
        return "failed: inertia ({positive}, {negative}, {zero})".format(**inertia)
    return f"not made ({so.get('detail')})"


def status(s):
    """`converged`, or `qp_failed (why)` for a status that carries a reason."""
    if isinstance(s, dict):
        return "; ".join(f"{k} ({v})" for k, v in s.items())
    return s


def row(rdv, scenario, k):
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "certificate.json"
        cmd = [rdv, "certify", "--scenario", f"scenarios/{scenario}.toml",
               "--kaggr", str(k), "--polish", "--json", str(out)]
        start = time.monotonic()
        subprocess.run(cmd, check=False, stdout=subprocess.DEVNULL)
        whole = time.monotonic() - start
        d = json.loads(out.read_text())
    p = d["polish"]
    stated = d["certificate"]
    relaxed = d.get("certificate_relaxed")
    final = relaxed or stated
    st = final.get("stationarity") or {}
    cert_time = stated["time_s"] + (relaxed["time_s"] if relaxed else 0.0)
    return (f"| {scenario} | {k:g} | {p['cost_before']:.6f} | {status(p['status'])} "
            f"| {len(p['iterations'])} | {p['time_s']:.2f} | {p['cost_after']:.6f} "
            f"| {100 * p['cost_change']:+.4f} % "
            f"| {p['rendezvous_before_s']:.3f} -> {p['rendezvous_after_s']:.3f} "
            f"| {stated['verdict']} | {relaxed['verdict'] if relaxed else '-'} "
            f"| {st.get('relative', float('nan')):.1e} | {second_order(final)} "
            f"| {cert_time:.2f} | {whole:.2f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rdv", default="target/debug/rdv")
    ap.add_argument("--scenarios", nargs="+", default=["straight", "turn90"])
    ap.add_argument("--k", nargs="+", type=float, default=[0, 0.25, 0.5, 0.75, 1])
    args = ap.parse_args()
    print("| scenario | k_aggr | PRONTO cost | polish | SQP iterations | polish [s] "
          "| polished cost | cost change | T_r [s] PRONTO -> polished "
          "| verdict (stated problem) | verdict with forced bounds moved "
          "| stationarity (relative) | second order | certify [s] | whole command [s] |")
    print("|" + "---|" * 15)
    for scenario in args.scenarios:
        for k in args.k:
            print(row(args.rdv, scenario, k), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
