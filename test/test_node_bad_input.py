"""Bad input to the running node: it keeps running, skips what it must, and counts it right.

Malformed Images of every kind, NaN and negative altitudes, out-of-order ping stamps, no and
stale altitude, refused run-time parameters, and a grid change in the middle of the stream.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rclpy")

from node_harness import (  # noqa: E402
    image_array,
    latest_diagnostics,
    ping_image,
    reliable_inputs,
    running,
    stamp_of,
    to_time,
    wait_for,
)
from rclpy.parameter import Parameter  # noqa: E402

from sss_canonical_ros.core import canonicalize  # noqa: E402
from sss_canonical_ros.core.altitude import AltitudeBuffer  # noqa: E402
from sss_canonical_ros.core.parameters import config_from_parameters, validate_parameters  # noqa: E402
from sss_canonical_ros.io.altitude_msgs import stamp_seconds  # noqa: E402

pytestmark = pytest.mark.ros

NS = "/bad"
OURS = {
    "slant_resolution": 0.1,
    "ground_resolution": 0.1,
    "altitude_type": "range",
    "lambertian_law": "cos2",  # compared ping by ping with canonicalize()
    "max_altitude_age": 0.5,
    "waterfall_height": 4,
    "waterfall_rate": 50.0,
}
PARAMS = {**OURS, **reliable_inputs(f"{NS}/sss/raw", f"{NS}/altitude")}
T0 = 2_000.0
N = 150  # samples per side


def malformed(row: np.ndarray, stamp: float) -> dict[str, object]:
    """One Image per way an Image can be wrong (the row is otherwise a fine mono16 ping)."""
    def ping(**changes):
        msg = ping_image(row, stamp)
        for k, v in changes.items():
            setattr(msg, k, v)
        return msg

    return {
        "encoding": ping(encoding="rgb8"),
        "short step": ping(step=row.size * 2 - 2, data=bytes(row.size * 2 - 2)),
        "data length": ping(data=bytes(row.tobytes()[:-3])),
        "height": ping(height=2, step=row.size, data=bytes(row.size * 2)),
        "odd width": ping(width=row.size - 1, step=(row.size - 1) * 2,
                          data=bytes((row.size - 1) * 2)),
        "zero width": ping(width=0, step=0, data=b""),
    }


def test_bad_input_is_skipped_and_counted() -> None:
    rng = np.random.default_rng(5)
    k = np.arange(50)
    alt_stamps = np.array([stamp_seconds(to_time(t)) for t in T0 + 0.1 * k])
    alt_values = (10.0 + 0.3 * np.sin(k)).astype(np.float32)
    alt_values[30], alt_values[31] = np.nan, -2.0  # the altimeter's gap, then a bad reading
    buffer = AltitudeBuffer(max_age=OURS["max_altitude_age"])
    for t, h in zip(alt_stamps, alt_values, strict=True):
        buffer.add(t, h)
    sent: dict[float, np.ndarray] = {}

    with running(NS, PARAMS) as (node, probe, executor):
        def send(row: np.ndarray, t: float, **kwargs) -> float:
            msg = ping_image(row, t, **kwargs)
            probe.ping_pub.publish(msg)
            sent[stamp_of(msg)] = row
            return stamp_of(msg)

        def canonical_at(stamp: float, timeout: float = 5.0):
            wait_for(executor, lambda: any(stamp_of(m) == stamp for m in probe.canonical),
                     timeout, f"the canonical ping at {stamp}")
            return next(m for m in probe.canonical if stamp_of(m) == stamp)

        for t, h in zip(alt_stamps, alt_values, strict=True):
            probe.send_range(t, h)
        latest_diagnostics(executor, probe, lambda d: d["altitudes_in"] == "50")

        # Good pings, stamps running backwards: each still gets its own altitude.
        rows = rng.integers(100, 4000, (10, 2 * N)).astype(np.uint16)
        good = [send(rows[j], T0 + 0.05 + 0.1 * j) for j in reversed(range(10))]
        cfg = config_from_parameters(validate_parameters(OURS))
        for stamp in good:
            expected = canonicalize(sent[stamp], buffer.at(stamp).altitude, cfg)
            np.testing.assert_array_equal(image_array(canonical_at(stamp))[0], expected)

        # Every malformed kind is skipped; a big-endian ping is not malformed.
        for msg in malformed(rows[0], T0 + 0.25).values():
            probe.ping_pub.publish(msg)
        little = send(rows[1], T0 + 0.36)
        big = send(rows[1], T0 + 0.361, bigendian=True)
        for stamp in (little, big):
            expected = canonicalize(rows[1], buffer.at(stamp).altitude, cfg)
            np.testing.assert_array_equal(image_array(canonical_at(stamp))[0], expected)

        # Altitude: none before the first sample, NaN / negative from k = 30 on (a gap lasts
        # from its stamp to the next valid sample; a ping just before it holds k = 29),
        # held 0.3 s after the last (max_altitude_age 0.5), stale 0.8 s after.
        no_altitude = [send(rows[2], T0 - 1.0)]
        invalid = [send(rows[2], t) for t in (alt_stamps[30], T0 + 3.05, alt_stamps[31] + 0.05)]
        held = send(rows[3], alt_stamps[-1] + 0.3)
        stale = [send(rows[3], alt_stamps[-1] + 0.8)]
        expected = canonicalize(rows[3], float(alt_values[-1]), cfg)
        np.testing.assert_array_equal(image_array(canonical_at(held))[0], expected)

        # Refused at run time: each with its reason, the running configuration untouched.
        refused = {
            "range": [Parameter("ground_resolution", value=-1.0)],
            "choice": [Parameter("lambertian_law", value="cos3")],
            "int range": [Parameter("waterfall_height", value=0)],
            "type": [Parameter("max_ground_range", value="far")],
        }
        for why, change in refused.items():
            (result,) = node.set_parameters(change)
            assert not result.successful and result.reason, why
        assert "lambertian_law must be one of" in node.set_parameters(
            [Parameter("lambertian_law", value="cos3")])[0].reason
        # Each value fine alone, together too fine a grid: refused by the core's config.
        result = node.set_parameters_atomically([
            Parameter("max_ground_range", value=1000.0),
            Parameter("ground_resolution", value=0.0001),
        ])
        assert not result.successful and "bins per side" in result.reason
        assert node.get_parameter("ground_resolution").value == 0.1
        after_refusal = send(rows[4], T0 + 1.05)
        assert image_array(canonical_at(after_refusal)).shape == (1, 2 * N)
        assert node.parameters["ground_resolution"] == 0.1

        # input_layout rows: height 2, port then starboard, each near to far.
        (result,) = node.set_parameters([Parameter("input_layout", value="rows")])
        assert result.successful, result.reason
        two_rows = ping_image(rows[6], T0 + 1.07)
        two_rows.height, two_rows.width, two_rows.step = 2, N, N * 2
        two_rows.data = np.stack([rows[6][:N][::-1], rows[6][N:]]).astype("<u2").tobytes()
        probe.ping_pub.publish(two_rows)
        layout_rows = stamp_of(two_rows)
        expected = canonicalize(rows[6], buffer.at(layout_rows).altitude, cfg)
        np.testing.assert_array_equal(image_array(canonical_at(layout_rows))[0], expected)
        (result,) = node.set_parameters([Parameter("input_layout", value="row")])
        assert result.successful, result.reason

        # A grid change mid-stream: applied before the next ping, the waterfall restarts.
        (result,) = node.set_parameters([Parameter("ground_resolution", value=0.2)])
        assert result.successful, result.reason
        coarse = send(rows[5], T0 + 1.15)
        expected = canonicalize(rows[5], buffer.at(coarse).altitude,
                                cfg.replace(ground_resolution=0.2))
        assert expected.shape == (N,)
        np.testing.assert_array_equal(image_array(canonical_at(coarse))[0], expected)
        wait_for(executor, lambda: probe.waterfalls and stamp_of(probe.waterfalls[-1]) == coarse,
                 5.0, "the waterfall of the new grid")
        picture = image_array(probe.waterfalls[-1])
        assert picture.shape == (4, N)
        assert np.all(picture[1:] == 0)  # only one ping on the new grid so far

        total = len(sent) + 6 + 1  # + the malformed and the two-row ping
        report = latest_diagnostics(executor, probe, lambda d: d["pings_in"] == str(total))

    # good, both endiannesses, held, after refusal, two-row, coarse
    n_out = len(good) + 2 + 1 + 1 + 1 + 1
    assert report["pings_out"] == str(n_out)
    assert report["skipped_bad_message"] == "6"
    assert report["skipped_no_altitude"] == str(len(no_altitude))
    assert report["skipped_invalid_altitude"] == str(len(invalid))
    assert report["skipped_stale_altitude"] == str(len(stale))
    assert n_out + 6 + len(no_altitude) + len(invalid) + len(stale) == total
    assert len(probe.canonical) == n_out
