#!/usr/bin/env python3
"""Writes the seed corpus of the `mavlink` fuzz target (fuzz/corpus/mavlink/)
with pymavlink: a short flight of both vehicles, MAVLink 1 and 2 heartbeats,
a stamp going back, non-finite fields, another system, and a truncated frame
in noise before a whole one.  Run from the root:  python3 fuzz/make_mavlink_corpus.py"""
import os
os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as m2
from pymavlink.dialects.v10 import common as m1
out = "fuzz/corpus/mavlink/"
def pack(mav, msg): return msg.pack(mav)
a2 = m2.MAVLink(None, srcSystem=1, srcComponent=1)
g2 = m2.MAVLink(None, srcSystem=2, srcComponent=1)
a1 = m1.MAVLink(None, srcSystem=1, srcComponent=1)
flight = b""
for k in range(5):
    flight += pack(a2, a2.local_position_ned_encode(40 * k, 1.0 * k, 2.0, -50.0, 17.0, 3.0, 0.1))
    flight += pack(a2, a2.attitude_encode(40 * k, 0.05, 0.0, 0.7, 0, 0, 0))
    flight += pack(g2, g2.local_position_ned_encode(40 * k, 0.5 * k, 0.0, 0.0, 18.0, 0.0, 0.0))
    flight += pack(a2, a2.wind_cov_encode(40000 * k, -4.3, 2.5, 0.0, 0, 0, 50, 0, 0))
open(out + "flight_v2.bin", "wb").write(flight)
open(out + "heartbeats_v1_v2.bin", "wb").write(
    pack(a1, a1.heartbeat_encode(1, 12, 0, 0, 4, 3)) + pack(g2, g2.heartbeat_encode(10, 12, 0, 0, 4, 3)))
back = pack(a2, a2.local_position_ned_encode(1000, 0, 0, -50, 17, 3, 0)) + pack(a2, a2.local_position_ned_encode(500, 9, 9, -9, 1, 1, 1))
open(out + "time_goes_back.bin", "wb").write(back)
nan = pack(a2, a2.local_position_ned_encode(10, float("nan"), 0, -50, float("inf"), 3, 0))
open(out + "non_finite.bin", "wb").write(nan)
frame = pack(a2, a2.local_position_ned_encode(0, 1e6, 1e6, -1e6, 0, 0, 0))
open(out + "truncated_and_noise.bin", "wb").write(frame[:10] + bytes(range(0xFD)) + frame[:-1] + frame + bytes(300))
gcs = m2.MAVLink(None, srcSystem=255, srcComponent=190)
open(out + "other_system.bin", "wb").write(pack(gcs, gcs.local_position_ned_encode(5, 5000, 5000, -300, 0, 0, 0)))
