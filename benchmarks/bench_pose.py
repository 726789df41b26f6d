#!/usr/bin/env python3
"""Pose benchmark: what the pose association and the per-side beam pattern add per ping.

Per ping, as the node does it (core.pipeline): the altitude lookup and the pipeline's decision,
then the canonical transform. The baseline (run in this process, each ping level and posed
back to back so that the load of a shared machine falls on both alike) is the level ping
without a pose source; the posed ping adds ``PoseBuffer.at`` at its stamp, the pose in the
decision, and the transform with that roll (one beam pattern per side). Medians of
``--repeats`` rounds of ``--pings``, in CPU time of this process (less disturbed by other work
on a shared machine than wall time).

"new" gives every ping its own altitude (replay interpolates between fixes; live, the first
ping after each fix); "held" repeats one altitude (live, the pings between two altitude fixes:
the node holds the newest) while the roll still changes, where the level transform reuses its
whole geometry and the rolled one recomputes the beam for the new roll.

Two tables: the transform alone (altitude from the topic, the fixed cos2 law) and the node's
defaults (topic_then_sonar, whose sonar estimator runs on every ping, and the adaptive law).

    .venv/bin/python benchmarks/bench_pose.py [--repeats 9] [--pings 200]
    .venv/bin/python benchmarks/bench_pose.py --altitude-source topic --law cos2   # one table
"""

from __future__ import annotations

import argparse
import os
import time

from harness import keep_dds_on_loopback

keep_dds_on_loopback()

import numpy as np  # noqa: E402

from sss_canonical_ros.core.altitude import AltitudeBuffer  # noqa: E402
from sss_canonical_ros.core.pipeline import PingPipeline  # noqa: E402
from sss_canonical_ros.core.pose import PoseBuffer  # noqa: E402

SLANT_RANGE = 60.0
#: altitude_source and lambertian_law of both pipelines (the table being measured).
ALTITUDE_SOURCE = "topic"
LAW = "cos2"


def _setup(n: int, pings: int, held: bool, rng: np.random.Generator):
    params = {"slant_resolution": SLANT_RANGE / n, "ground_resolution": 0.05,
              "lambertian_law": LAW, "altitude_source": ALTITUDE_SOURCE}
    rows = rng.integers(0, 65535, (pings, 2 * n)).astype(np.uint16)
    stamps = 100.0 + 0.1 * np.arange(pings) + 0.05  # between the 10 Hz fixes
    altitudes = AltitudeBuffer(max_age=1e9)
    poses = PoseBuffer(max_age=1.0)
    for i in range(pings + 1):
        t = 100.0 + 0.1 * i
        altitudes.add(t if not held else 0.0, 8.0 + np.sin(i) if not held else 8.0)
        poses.add(t, 2.0 * i, 0.5 * i, 37.0 + 0.1 * i, 5.0 * np.sin(0.9 * i), 1.0)
    return params, rows, stamps, altitudes, poses


def _level_ping(pipe: PingPipeline, row, t, altitudes) -> None:
    d = pipe.decide(row, altitudes.at(t))
    pipe.canonicalize(row, d.altitude, d.slant_resolution)


def _posed_ping(pipe: PingPipeline, row, t, altitudes, poses) -> None:
    d = pipe.decide(row, altitudes.at(t), pose=poses.at(t))
    pipe.canonicalize(row, d.altitude, d.slant_resolution, d.roll_deg or None)


def _round(level_pipe, posed_pipe, rows, stamps, altitudes, poses, posed_first: bool):
    """One round: each ping level and posed back to back (the order alternating by round),
    so that a load spike falls on both; CPU seconds of each."""
    clock = time.process_time
    level = posed = 0.0
    for row, t in zip(rows, stamps, strict=True):
        if posed_first:
            t0 = clock()
            _posed_ping(posed_pipe, row, t, altitudes, poses)
            t1 = clock()
            _level_ping(level_pipe, row, t, altitudes)
            t2 = clock()
            posed, level = posed + t1 - t0, level + t2 - t1
        else:
            t0 = clock()
            _level_ping(level_pipe, row, t, altitudes)
            t1 = clock()
            _posed_ping(posed_pipe, row, t, altitudes, poses)
            t2 = clock()
            level, posed = level + t1 - t0, posed + t2 - t1
    return level, posed


#: (what it is, altitude_source, lambertian_law) of each table, when none is chosen.
READINGS = (
    ("the transform alone", "topic", "cos2"),
    ("the node's defaults", "topic_then_sonar", "adaptive"),
)


def _table(label: str, source: str, law: str, repeats: int, pings: int,
           rng: np.random.Generator) -> None:
    global ALTITUDE_SOURCE, LAW
    ALTITUDE_SOURCE, LAW = source, law
    print(f"\n{label}: altitude_source {source}, law {law}")
    header = (f"{'samples':>9} | {'altitude':>8} | {'level ms':>8} | {'pose+roll ms':>12} | "
              f"{'added':>7}")
    print(header)
    print("-" * len(header))
    for n in (1024, 2048, 4096, 8192):
        for held in (False, True):
            params, rows, stamps, altitudes, poses = _setup(n, pings, held, rng)
            level_pipe, posed_pipe = PingPipeline(params), PingPipeline(params)
            _round(level_pipe, posed_pipe, rows[:2], stamps[:2], altitudes, poses, False)
            level_times, posed_times = [], []
            for r in range(repeats):
                level_s, posed_s = _round(level_pipe, posed_pipe, rows, stamps, altitudes,
                                          poses, posed_first=bool(r % 2))
                level_times.append(level_s)
                posed_times.append(posed_s)
            level = float(np.median(level_times)) / pings
            posed = float(np.median(posed_times)) / pings
            print(f"{'2x' + str(n):>9} | {'held' if held else 'new':>8} | {level * 1e3:8.3f} | "
                  f"{posed * 1e3:12.3f} | {100 * (posed / level - 1):+6.1f}%")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=9, help="rounds per measurement (median)")
    ap.add_argument("--pings", type=int, default=200, help="pings per round")
    ap.add_argument("--altitude-source", choices=("topic", "sonar", "topic_then_sonar"),
                    help="one table with this altitude_source (default: two tables, the "
                    "transform alone with topic and cos2, and the node's defaults)")
    ap.add_argument("--law", default="cos2", help="lambertian_law with --altitude-source")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    print(f"per-ping core CPU time (decision + transform), {SLANT_RANGE:g} m slant range per side, "
          f"0.05 m bins; median of {args.repeats} rounds of {args.pings} pings; "
          f"load {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    readings = READINGS if args.altitude_source is None else (
        ("chosen", args.altitude_source, args.law),)
    for label, source, law in readings:
        _table(label, source, law, args.repeats, args.pings, rng)
    print("\ntarget: the pose and the per-side beam add <= 10 % per ping with a new altitude "
          "(interpolated between fixes, the usual case)")


if __name__ == "__main__":
    main()
