#!/usr/bin/env python3
"""Flies `rdv companion` against the pymavlink autopilot emulator of the
tests (tests/python/mavlink_emulator.py) and prints what a flight-software
team asks first: the setpoint stream's rate and largest gap, the replans'
solve times, the touchdown errors, and how long a telemetry loss takes to
turn into a go-around.

    python3 bench/companion.py --rdv target/release/rdv [--turbulence light] [--seed 3] [--load]

`--load` runs a busy loop on every core meanwhile (the stream must not
care). The scenario is the straight one with the manoeuvre at 10 s.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import pathlib
import signal
import socket
import statistics
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "python"))

from mavlink_emulator import Emulator  # noqa: E402


def spin() -> None:
    while True:
        pass


def flight(rdv: str, turbulence: str, seed: int, silence: bool) -> dict[str, object]:
    text = (ROOT / "scenarios" / "straight.toml").read_text().replace("start_time_s = 50.0", "start_time_s = 10.0")
    with tempfile.TemporaryDirectory() as tmp, socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        s.close()
        scenario = pathlib.Path(tmp) / "short.toml"
        scenario.write_text(text)
        log = pathlib.Path(tmp) / "c.mcap"
        proc = subprocess.Popen(
            [rdv, "companion", "--mavlink", f"udpout:127.0.0.1:{port}", "--scenario", str(scenario), "--log", str(log)],
            stderr=subprocess.DEVNULL,
        )
        em = Emulator(port, text, turbulence=turbulence, seed=seed)
        try:
            if silence:
                em.run(90.0, silence_below=(20.0, 1.0), until_status="rdv: go-around", after_touchdown=1.0,
                       alive=lambda: proc.poll() is None)
            else:
                em.run(150.0, alive=lambda: proc.poll() is None)
        finally:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=30)
        from mcap.reader import make_reader

        solve = []
        with log.open("rb") as f:
            for _, ch, m in make_reader(f).iter_messages(topics=["/replan"]):
                solve.append(json.loads(m.data)["solve_time_s"])
    times = [t for t, _ in em.received.uav_setpoints]
    gaps = [b - a for a, b in zip(times, times[1:])]
    out: dict[str, object] = {
        "setpoints": len(times),
        "rate_hz": (len(times) - 1) / (times[-1] - times[0]),
        "max_gap_ms": 1000 * max(gaps),
        "replans": len(solve),
        "replan_ms_median": 1000 * statistics.median(solve),
        "replan_ms_max": 1000 * max(solve),
    }
    if silence and em.silent_uav is not None:
        last = max(t for t in em.uav_sent if t < em.silent_uav[0])
        go = [t for t, text in em.received.status if text.startswith("rdv: go-around")]
        out["go_around_after_last_telemetry_ms"] = 1000 * (go[0] - last) if go else None
    elif em.touchdown is not None:
        td = em.touchdown
        out.update(e_x=td.e_x, e_y=td.e_y, e_v=td.e_v, e_chi_deg=td.e_chi * 57.29578, sink_rate=td.sink_rate)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rdv", default=str(ROOT / "target" / "release" / "rdv"))
    ap.add_argument("--turbulence", default="light")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--load", action="store_true", help="a busy loop on every core meanwhile")
    a = ap.parse_args()
    load = [multiprocessing.Process(target=spin, daemon=True) for _ in range(multiprocessing.cpu_count())] if a.load else []
    for p in load:
        p.start()
    try:
        print("landing  ", json.dumps(flight(a.rdv, a.turbulence, a.seed, False)))
        print("telemetry", json.dumps(flight(a.rdv, a.turbulence, a.seed + 1, True)))
    finally:
        for p in load:
            p.terminate()


if __name__ == "__main__":
    main()
