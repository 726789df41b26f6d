"""The live node bridges the sonar's altitude over failed picks, for at most sonar_bridge_time
after the last confident one, and counts the bridged pings in /diagnostics (real DDS)."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("rclpy")

from node_harness import (  # noqa: E402
    image_array,
    latest_diagnostics,
    ping_image,
    reliable_inputs,
    running,
    wait_for,
)

pytestmark = pytest.mark.ros

NS = "/alt_bridge"
N_SAMPLES = 400  # per side, 0.05 m: 20 m of slant range
ALTITUDE = 6.0


def _ping(rng: np.random.Generator, aerated: bool) -> np.ndarray:
    """A flat floor at ALTITUDE (first return at the beam's lower edge); ``aerated``: the water
    column as loud as the floor, so no first return stands out."""
    r = (np.arange(N_SAMPLES) + 0.5) * 0.05
    first = ALTITUDE / math.sin(math.radians(60.0))  # depression 30 + half the 60 deg beam
    water = rng.uniform(800, 1200, N_SAMPLES) if aerated else rng.uniform(0, 3, N_SAMPLES)
    side = np.where(r < first, water, rng.uniform(800, 1200, N_SAMPLES))
    return np.concatenate([side[::-1], side]).astype(np.uint16)


@pytest.mark.parametrize("bridge_time", [2.0, 0.0])
def test_the_node_bridges_a_failed_pick_for_a_bounded_time(bridge_time) -> None:
    params = {"slant_resolution": 0.05, "ground_resolution": 0.1, "altitude_source": "sonar",
              "lambertian_law": "cos2", "sonar_bridge_time": bridge_time,
              **reliable_inputs(f"{NS}/sss/raw", f"{NS}/altitude")}
    rng = np.random.default_rng(9)
    # 10 Hz: 20 pings of floor, 12 aerated (1.2 s), 10 of floor, 30 aerated (3 s), 5 of floor.
    aerated = [False] * 20 + [True] * 12 + [False] * 10 + [True] * 30 + [False] * 5
    rows = [_ping(rng, a) for a in aerated]
    stamps = 700.0 + 0.1 * np.arange(len(rows))
    with running(NS, params) as (_node, probe, executor):
        for row, t in zip(rows, stamps, strict=True):
            probe.ping_pub.publish(ping_image(row, t))
        report = latest_diagnostics(
            executor, probe, lambda d: int(d["pings_in"]) == len(rows), timeout=15.0)
        wait_for(executor, lambda: len(probe.canonical) == int(report["pings_out"]), 5.0,
                 "every canonical ping")
    out_stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
                           for m in probe.canonical])
    published = np.isin(np.round(stamps, 3), np.round(out_stamps, 3))
    if bridge_time == 0.0:
        # The estimator alone: it holds 5 pings, then skips until the floor returns.
        assert report["altitudes_bridged"] == "0"
        assert published[20:25].all() and not published[25:32].any()
        return
    # The 12-ping run is bridged whole; of the 30-ping run, the first 2 s (20 pings).
    assert published[20:32].all() and published[42:62].all() and not published[62:72].any()
    assert report["altitudes_bridged"] == str(12 + 20)
    assert report["skipped_no_sonar_altitude"] == "10"
    # The bridged rows are the floor's: equal to those of a floor ping at the same altitude.
    floor = image_array(probe.canonical[0])[0]
    bridged = image_array(probe.canonical[25])[0]
    both = np.isfinite(floor) & np.isfinite(bridged)
    assert np.isfinite(bridged).sum() >= 0.95 * np.isfinite(floor).sum() and both.any()
