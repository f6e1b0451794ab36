"""`rdv companion` end to end over UDP on localhost, against a pymavlink
autopilot emulator (mavlink_emulator.py) that flies both vehicles with rdv's
truth simulator in real time (docs/companion.md).

The scenario is the straight one with the manoeuvre starting 10 s after
engagement instead of 50 s (the cruise before it is level flight beside the
UGV), so that a landing takes about 75 s instead of 115 s.
"""

from __future__ import annotations

import json
import os
import pathlib
import signal
import socket
import subprocess
from typing import Any

import pytest

from mavlink_emulator import Emulator

ROOT = pathlib.Path(__file__).resolve().parents[2]
RDV = os.environ.get("RDV_BIN", str(ROOT / "target" / "release" / "rdv"))
TOLERANCE = {"e_x": 0.5, "e_y": 0.5, "e_v": 0.5, "e_chi": 0.0349, "sink_rate": 1.0}  # [touchdown] defaults


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def short_straight() -> str:
    text = (ROOT / "scenarios" / "straight.toml").read_text()
    assert "start_time_s = 50.0" in text
    return text.replace("start_time_s = 50.0", "start_time_s = 10.0")


class Companion:
    """`rdv companion` as a child process on `udpout` to the emulator's port."""

    def __init__(self, tmp: pathlib.Path, port: int, *extra: str) -> None:
        self.scenario = tmp / "short.toml"
        self.scenario.write_text(short_straight())
        self.log = tmp / "companion.mcap"
        self.stderr = tmp / "companion.err"
        self.proc = subprocess.Popen(
            [RDV, "companion", "--mavlink", f"udpout:127.0.0.1:{port}", "--scenario", str(self.scenario),
             "--kaggr", "0.5", "--log", str(self.log), *extra],
            stderr=self.stderr.open("w"),
        )

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self) -> int:
        self.proc.send_signal(signal.SIGINT)
        return self.proc.wait(timeout=30)


def read_log(path: pathlib.Path) -> tuple[dict[str, list[Any]], dict[str, str]]:
    from mcap.reader import make_reader

    with path.open("rb") as f:
        reader = make_reader(f)
        topics: dict[str, list[Any]] = {}
        for _, channel, message in reader.iter_messages():
            topics.setdefault(channel.topic, []).append(json.loads(message.data))
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    return topics, meta["rdv.companion"]


def gaps(times: list[float]) -> list[float]:
    return [b - a for a, b in zip(times, times[1:])]


@pytest.fixture(scope="module")
def landing(tmp_path_factory: pytest.TempPathFactory) -> tuple[Emulator, Companion, int]:
    """One landing in light turbulence, with 10,000 random bytes and
    truncated frames at 20 s and a second ground station every 0.5 s."""
    tmp = tmp_path_factory.mktemp("landing")
    port = free_port()
    emulator = Emulator(port, short_straight(), turbulence="light", seed=3)
    companion = Companion(tmp, port)
    try:
        emulator.run(150.0, garbage_at=20.0, gcs_every=0.5, alive=companion.alive)
    finally:
        code = companion.stop()
    return emulator, companion, code


def test_it_lands_within_the_tolerances(landing: tuple[Emulator, Companion, int]) -> None:
    emulator, companion, code = landing
    assert code == 0, companion.stderr.read_text()
    td = emulator.touchdown
    assert td is not None, emulator.received.status
    for name, tol in TOLERANCE.items():
        assert abs(getattr(td, name)) <= tol, (name, td)
    texts = [t for _, t in emulator.received.status]
    for expected in ("rdv: planning", "rdv: tracking", "rdv: landing", "rdv: touchdown"):
        assert expected in texts, texts
    assert not any(t.startswith("rdv: go-around") for t in texts), texts


def test_the_setpoint_stream_never_pauses(landing: tuple[Emulator, Companion, int]) -> None:
    """At least 10 Hz (20 Hz asked), no gap of 150 ms, replans included."""
    emulator, companion, _ = landing
    times = [t for t, _ in emulator.received.uav_setpoints]
    assert len(times) > 100
    rate = (len(times) - 1) / (times[-1] - times[0])
    assert rate >= 10.0, rate
    assert max(gaps(times)) < 0.150, max(gaps(times))
    ugv = [t for t, _ in emulator.received.ugv_setpoints]
    assert max(gaps(ugv)) < 0.150
    topics, _ = read_log(companion.log)
    replans = topics["/replan"]
    assert len(replans) >= 30, len(replans)
    assert all(r["status"] in ("iteration_limit", "converged") for r in replans)
    # during each replan: its window [end - solve time, end] on rdv's clock
    # put on the emulator's by the `rdv: planning` text, logged when sent
    # and stamped when received (localhost: well under a millisecond)
    sent = next(r["t"] for r in topics["/companion/status"] if r["text"] == "rdv: planning")
    received = next(t for t, text in emulator.received.status if text == "rdv: planning")
    offset = received - sent
    # every replan, however short (how many last over 20 ms depends on the
    # machine: 9 of 71 in one CI run, most of them on this one)
    for r in replans:
        end = r["t"] + offset
        start = end - r["solve_time_s"]
        around = [t for t in times if start - 0.15 <= t <= end + 0.15]
        assert len(around) >= 4 and max(gaps(around)) < 0.150, (r, around)
        if r["solve_time_s"] > 0.06:
            assert any(start <= t <= end for t in times), r


def test_hostile_bytes_and_other_systems_are_ignored(landing: tuple[Emulator, Companion, int]) -> None:
    emulator, companion, _ = landing
    topics, meta = read_log(companion.log)
    counters = json.loads(meta["counters"])
    assert counters["other_system"] >= 100, counters
    assert counters["accepted"] > 1000, counters
    # each vehicle's sequence numbers arrive without a gap on localhost:
    # the truncated frames (system 1's) never counted as frames
    assert counters["sequence_gaps"] <= 10, counters
    # the ground station's position (5 km off) and the truncated frame's
    # (1000 km off) never reached the plan: every sent setpoint is near
    sent = [r["setpoints"]["uav"]["position"] for r in topics["/mavlink/tx"]]
    assert all(abs(p[0]) < 3000 and abs(p[1]) < 3000 for p in sent)
    # and the stream went on across the garbage at 20 s
    times = [t for t, _ in emulator.received.uav_setpoints]
    around = [t for t in times if 18.0 < t < 25.0]
    assert len(around) > 100 and max(gaps(around)) < 0.150


def test_the_log_is_valid_and_closed_on_sigint(landing: tuple[Emulator, Companion, int]) -> None:
    emulator, companion, _ = landing
    topics, meta = read_log(companion.log)
    for topic in ("/companion/tf/uav", "/companion/tf/ugv", "/companion/state", "/plan", "/replan",
                  "/mavlink/rx", "/mavlink/tx", "/companion/status"):
        assert topics.get(topic), topic
    assert topics["/companion/status"][-1]["text"] == "rdv: stopped"
    # every setpoint the emulator received was logged (rdv went on
    # sending after the emulator stopped listening)
    assert len(topics["/mavlink/tx"]) >= len(emulator.received.uav_setpoints)
    kinds = {r["message"]["type"] for r in topics["/mavlink/rx"]}
    assert {"HEARTBEAT", "LOCAL_POSITION_NED", "ATTITUDE", "WIND_COV"} <= kinds, kinds
    assert meta["mavlink"].startswith("udpout:127.0.0.1:")


@pytest.mark.xdist_group("companion_go_around")
def test_lost_telemetry_on_final_goes_around(tmp_path: pathlib.Path) -> None:
    """The UAV's telemetry stops for 1 s once it is below 20 m on its final
    descent (the go-around's safe height is 30 m): `rdv: go-around:
    telemetry UAV` within the timeout plus 200 ms of its last message, then
    climb-out setpoints."""
    port = free_port()
    emulator = Emulator(port, short_straight(), turbulence="light", seed=4)
    companion = Companion(tmp_path, port)
    try:
        emulator.run(
            90.0, silence_below=(20.0, 1.0), until_status="rdv: go-around", after_touchdown=3.0, alive=companion.alive
        )
    finally:
        code = companion.stop()
    assert code == 0, companion.stderr.read_text()
    assert emulator.silent_uav is not None
    silent_from = emulator.silent_uav[0]
    last_uav = max(t for t in emulator.uav_sent if t < silent_from)
    go = [(t, text) for t, text in emulator.received.status if text.startswith("rdv: go-around")]
    assert go, emulator.received.status
    t_go, text = go[0]
    assert text == "rdv: go-around: telemetry UAV"
    assert t_go - last_uav <= 0.5 + 0.2, (t_go, last_uav)
    after = [sp for t, sp in emulator.received.uav_setpoints if t > t_go + 0.1]
    assert len(after) > 20
    # climbing: the height asked rises, the velocity asked points up
    heights = [-sp.z for sp in after]
    assert heights[-1] > heights[0] + 1.0, heights[:3]
    assert all(sp.vz < 0.0 for sp in after[:10])
    # the UGV is told to hold its speed: position ignored, velocity set
    ugv_after = [sp for t, sp in emulator.received.ugv_setpoints if t > t_go + 0.1]
    assert ugv_after and all(sp.type_mask & 0b111 == 0b111 for sp in ugv_after)
    assert emulator.touchdown is None
