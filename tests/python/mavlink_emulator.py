"""An autopilot emulator for `rdv companion`: both vehicles over MAVLink.

It flies the UAV and the UGV with rdv's truth simulator (`rdv._rdv.Vehicles`:
the point-mass UAV in the scenario's turbulence, the lagged UGV) in real
time, streams their telemetry with pymavlink as PX4 would (`HEARTBEAT`,
`LOCAL_POSITION_NED`, `ATTITUDE`, `WIND_COV` at `rate` Hz, MAVLink 2), and
applies the setpoints it receives (`SET_POSITION_TARGET_LOCAL_NED`) through a
simple guidance law, documented in docs/companion.md ("The emulator"):

    a = a_sp + KP (p_sp - p) + KV (v_sp - v)

(position terms left out where the type mask ignores the position), the UAV's
commanded inertial acceleration, which the simulator's inner loop turns into
thrust, lift and roll rate; the UGV takes the part of `a` along its path.

The vehicles' shared local NED frame is the scenario's frame turned by
`frame_yaw` and moved by `frame_offset`, so rdv has to place the path itself.
"""

from __future__ import annotations

import math
import os
import socket
import time
from dataclasses import dataclass, field
from typing import Any, Callable

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

import rdv  # noqa: E402

KP = 0.25  # 1/s^2: position gain (natural frequency 0.5 rad/s)
KV = 1.0  # 1/s: velocity gain (damping ratio 1)
WIND_TIME = 5.0  # s: the wind estimate's time constant
POSITION_IGNORED = 0b111  # type mask bits of x, y, z


@dataclass
class Received:
    """What the emulator received from rdv, with its receive times [s]."""

    uav_setpoints: list[tuple[float, Any]] = field(default_factory=list)
    ugv_setpoints: list[tuple[float, Any]] = field(default_factory=list)
    status: list[tuple[float, str]] = field(default_factory=list)
    heartbeats: list[float] = field(default_factory=list)


@dataclass
class Touchdown:
    """The true state when the UAV's height above the UGV fell to 0.1 m."""

    t: float
    e_x: float
    e_y: float
    e_v: float
    e_chi: float
    sink_rate: float


class Emulator:
    """Both vehicles on one UDP socket (`udpin:127.0.0.1:port`), rdv the peer."""

    def __init__(
        self,
        port: int,
        scenario_text: str,
        turbulence: str = "light",
        seed: int = 1,
        rate: float = 40.0,
        frame_yaw: float = 0.5,
        frame_offset: tuple[float, float] = (120.0, -40.0),
    ) -> None:
        self.link = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{port}", source_system=1, source_component=1
        )
        self.vehicles = rdv._rdv.Vehicles(scenario_text, turbulence=turbulence, seed=seed)
        self.rate = rate
        self.yaw = frame_yaw
        self.offset = frame_offset
        self.received = Received()
        self.encoders: dict[int, Any] = {}
        self.uav_sp: Any = None
        self.ugv_sp: Any = None
        self.start = time.monotonic()
        self.boot_ms = 0
        self.silent_uav: tuple[float, float] | None = None
        self.touchdown: Touchdown | None = None
        self.uav_sent: list[float] = []
        self.wind_estimate: list[float] | None = None

    # frames -------------------------------------------------------------
    def to_local(self, v: list[float], point: bool) -> list[float]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        r = [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
        if point:
            r[0] += self.offset[0]
            r[1] += self.offset[1]
        return r

    def to_scenario(self, v: list[float], point: bool) -> list[float]:
        if point:
            v = [v[0] - self.offset[0], v[1] - self.offset[1], v[2]]
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return [c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]]

    def now(self) -> float:
        return time.monotonic() - self.start

    # the link -----------------------------------------------------------
    def send(self, sysid: int, msg: Any) -> None:
        """Sends as vehicle `sysid`: each vehicle its own encoder, so each
        has its own sequence numbers, as two autopilots would."""
        if sysid not in self.encoders:
            self.encoders[sysid] = mavlink2.MAVLink(self.link, srcSystem=sysid, srcComponent=1)
        self.encoders[sysid].send(msg)

    def peer(self) -> Any:
        """rdv's address, once it has sent anything (pymavlink's udpin
        replies to every address it has heard from)."""
        return next(iter(self.link.clients), None)

    def poll(self) -> None:
        while True:
            m = self.link.recv_match(blocking=False)
            if m is None:
                return
            t = self.now()
            kind = m.get_type()
            if kind == "SET_POSITION_TARGET_LOCAL_NED":
                if m.target_system == 1:
                    self.uav_sp = m
                    self.received.uav_setpoints.append((t, m))
                elif m.target_system == 2:
                    self.ugv_sp = m
                    self.received.ugv_setpoints.append((t, m))
            elif kind == "STATUSTEXT":
                self.received.status.append((t, m.text))
            elif kind == "HEARTBEAT":
                self.received.heartbeats.append(t)

    def telemetry(self, k: int) -> None:
        st = self.vehicles.state()
        # the autopilot's wind estimate: a first-order low-pass (5 s) of the
        # true wind at the UAV, as rdv's simulator models it
        w = st["wind"]
        if self.wind_estimate is None:
            self.wind_estimate = list(w)
        gain = 1.0 - math.exp(-1.0 / (self.rate * WIND_TIME))
        self.wind_estimate = [e + gain * (x - e) for e, x in zip(self.wind_estimate, w)]
        ms = int(self.now() * 1000)
        if self.peer() is None:
            return
        silent = self.silent_uav is not None and self.silent_uav[0] <= self.now() < self.silent_uav[1]
        p = self.to_local(st["uav_position"], True)
        v = self.to_local(st["uav_velocity"], False)
        if not silent:
            self.send(1, mavlink2.MAVLink_local_position_ned_message(ms, *p, *v))
            yaw = math.atan2(v[1], v[0])
            self.send(1, mavlink2.MAVLink_attitude_message(ms, st["roll"], st["flight_path"], yaw, 0, 0, 0))
            if k % 4 == 0:
                w = self.to_local(self.wind_estimate or st["wind"], False)
                self.send(1, mavlink2.MAVLink_wind_cov_message(ms * 1000, *w, 0, 0, -p[2], 0, 0))
            self.uav_sent.append(self.now())
        g = self.to_local(st["ugv_position"], True)
        gv = self.to_local(st["ugv_velocity"], False)
        self.send(2, mavlink2.MAVLink_local_position_ned_message(ms, *g, *gv))
        if k % int(self.rate) == 0:
            for sysid, kind in ((1, mavutil.mavlink.MAV_TYPE_FIXED_WING), (2, mavutil.mavlink.MAV_TYPE_GROUND_ROVER)):
                if sysid == 1 and silent:
                    continue
                self.send(sysid, mavlink2.MAVLink_heartbeat_message(kind, mavutil.mavlink.MAV_AUTOPILOT_PX4, 0, 0, 4, 3))

    # guidance -------------------------------------------------------------
    def commands(self) -> tuple[list[float], float]:
        st = self.vehicles.state()
        accel = [0.0, 0.0, 0.0]
        if self.uav_sp is not None:
            accel = self.guidance(self.uav_sp, st["uav_position"], st["uav_velocity"])
        ugv_accel = 0.0
        if self.ugv_sp is not None:
            a = self.guidance(self.ugv_sp, st["ugv_position"], st["ugv_velocity"])
            gv = st["ugv_velocity"]
            speed = math.hypot(gv[0], gv[1])
            if speed > 0.1:
                ugv_accel = (a[0] * gv[0] + a[1] * gv[1]) / speed
        return accel, ugv_accel

    def guidance(self, sp: Any, p: list[float], v: list[float]) -> list[float]:
        """The guidance law above, in the scenario's frame."""
        a_sp = self.to_scenario([sp.afx, sp.afy, sp.afz], False)
        v_sp = self.to_scenario([sp.vx, sp.vy, sp.vz], False)
        a = [a_sp[i] + KV * (v_sp[i] - v[i]) for i in range(3)]
        if not sp.type_mask & POSITION_IGNORED:
            p_sp = self.to_scenario([sp.x, sp.y, sp.z], True)
            a = [a[i] + KP * (p_sp[i] - p[i]) for i in range(3)]
        return a

    def errors(self) -> tuple[float, float, float, float, float, float]:
        """The true e_x, e_y, e_z, e_v, e_chi and sink rate (model.md §4)."""
        st = self.vehicles.state()
        p, g, gv = st["uav_position"], st["ugv_position"], st["ugv_velocity"]
        chi_g = math.atan2(gv[1], gv[0])
        c, s = math.cos(chi_g), math.sin(chi_g)
        dn, de = p[0] - g[0], p[1] - g[1]
        v = st["uav_velocity"]
        e_chi = (st["course"] - chi_g + math.pi) % (2 * math.pi) - math.pi
        e_v = math.sqrt(sum(x * x for x in v)) - math.hypot(gv[0], gv[1])
        return c * dn + s * de, -s * dn + c * de, p[2], e_v, e_chi, v[2]

    # the run ------------------------------------------------------------
    def run(
        self,
        duration: float,
        after_touchdown: float = 1.5,
        garbage_at: float | None = None,
        gcs_every: float | None = None,
        silence_below: tuple[float, float] | None = None,
        until_status: str | None = None,
        alive: Callable[[], bool] = lambda: True,
    ) -> None:
        """Flies in real time for up to `duration` s, and `after_touchdown` s
        past the touchdown; 10,000 random bytes and truncated frames at
        `garbage_at` s; a second ground station's messages every `gcs_every`
        s; the UAV's telemetry silent for `silence_below[1]` s once its
        height is under `silence_below[0]` m; stops `after_touchdown` s after
        a `STATUSTEXT` starting `until_status`; at once if `alive()` is false."""
        dt = 1.0 / self.rate
        gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        k = 0
        end = duration
        next_t = self.now()
        while self.now() < end and alive():
            self.poll()
            accel, ugv_accel = self.commands()
            self.vehicles.advance(accel, ugv_accel, dt)
            ex, ey, ez, ev, echi, sink = self.errors()
            if silence_below is not None and self.silent_uav is None and -ez < silence_below[0]:
                self.silent_uav = (self.now(), self.now() + silence_below[1])
            self.telemetry(k)
            if self.touchdown is None and ez >= -0.1 and self.vehicles.state()["t"] > 5.0:
                self.touchdown = Touchdown(self.now(), ex, ey, ev, echi, sink)
                end = min(end, self.now() + after_touchdown)
            if until_status is not None and any(t.startswith(until_status) for _, t in self.received.status):
                until_status = None
                end = min(end, self.now() + after_touchdown)
            peer = self.peer()
            if garbage_at is not None and peer is not None and self.now() >= garbage_at:
                garbage_at = None
                self.garbage(gcs, peer)
            if gcs_every is not None and peer is not None and k % max(1, int(gcs_every * self.rate)) == 0:
                self.ground_station(gcs, peer)
            k += 1
            next_t += dt
            pause = next_t - self.now()
            if pause > 0:
                time.sleep(pause)
        gcs.close()

    def garbage(self, sock: socket.socket, peer: Any) -> None:
        """10,000 random bytes and truncated frames, to rdv's port."""
        rnd = os.urandom(10_000)
        for i in range(0, len(rnd), 500):
            sock.sendto(rnd[i : i + 500], peer)
        mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
        frame = mav.local_position_ned_encode(0, 1e6, 1e6, -1e6, 0, 0, 0).pack(mav)
        for cut in (3, 10, len(frame) - 1):
            sock.sendto(frame[:cut], peer)

    def ground_station(self, sock: socket.socket, peer: Any) -> None:
        """A second ground station (system 255): a heartbeat and a position far off."""
        mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
        hb = mav.heartbeat_encode(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        pos = mav.local_position_ned_encode(int(self.now() * 1000), 5000, 5000, -300, 0, 0, 0)
        for m in (hb, pos):
            sock.sendto(m.pack(mav), peer)
