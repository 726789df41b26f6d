"""Altitude from the sonar (core/bottom.py): first returns, fusion, smoothing, the real survey."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sss_canonical_ros.core import (
    CanonicalConfig,
    SonarAltitudeEstimator,
    first_return_ranges,
    range_fields,
    select_altitude,
)
from sss_canonical_ros.core.altitude import AltitudeLookup
from sss_canonical_ros.core.bottom import NO_RETURN, NO_SONAR_ALTITUDE, OUTLIER, SIDES_DISAGREE
from sss_canonical_ros.core.parameters import validate_parameters
from sss_canonical_ros.errors import ConfigError
from sss_canonical_ros.evaluation.altitude import trace_altitude

DR = 0.03
N = 1000
CFG = CanonicalConfig(slant_resolution=DR, ground_resolution=0.05)
EDGE = math.sin(math.radians(60.0))  # default beam: lower edge at 30 + 60/2 degrees


def _side(h: float, rng: np.random.Generator, pitch_deg: float = 0.0,
          targets: tuple[tuple[float, float], ...] = ()) -> np.ndarray:
    """One side near to far: transmit pulse, water column, seafloor from the beam's edge."""
    r = (np.arange(N) + 0.5) * DR
    first = h / (EDGE * math.cos(math.radians(pitch_deg)))
    floor = np.clip((r - first) / 0.1 + 0.5, 0.0, 1.0)  # a 10 cm rise at the edge
    x = 60.0 * rng.exponential(1.0, N) + 3000.0 * floor * rng.gamma(4.0, 0.25, N)
    for start, length in targets:  # bright objects in the water column
        x[(r >= start) & (r < start + length)] = 20000.0
    x[:6] = 32767.0  # the saturated transmit pulse
    return x


def _row(port: np.ndarray, starboard: np.ndarray) -> np.ndarray:
    return np.concatenate([port[::-1], starboard]).astype(np.uint16)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(h=st.floats(1.0, 12.0), pitch=st.floats(-25.0, 25.0), seed=st.integers(0, 2**16))
def test_first_return_gives_the_altitude_on_a_flat_floor(h, pitch, seed):
    rng = np.random.default_rng(seed)
    row = _row(_side(h, rng, pitch), _side(h, rng, pitch))
    got = SonarAltitudeEstimator(CFG)(row, pitch_deg=pitch)
    assert got.reason == "ok" and not got.held
    assert abs(got.altitude - h) <= 0.01 * h + 3 * DR, (got, h)
    assert all(r > 10 * DR for r in got.first_return)  # not the transmit pulse


def test_a_fish_in_the_water_column_is_passed_over():
    rng = np.random.default_rng(2)
    h = 6.0
    sides = np.stack([_side(h, rng, targets=((3.0, 0.12),)), _side(h, rng)])
    ranges = first_return_ranges(sides, CFG)
    np.testing.assert_allclose(ranges, h / EDGE, atol=3 * DR)


def test_a_long_target_followed_by_water_is_not_the_floor_even_on_the_first_ping():
    rng = np.random.default_rng(3)
    h = 5.0
    long_target = ((2.5, 1.5),)  # a floating object, longer than the persistence range
    first = SonarAltitudeEstimator(CFG)(_row(_side(h, rng, targets=long_target), _side(h, rng)))
    assert first.reason == "ok" and abs(first.altitude - h) < 0.1
    assert abs(first.first_return[0] - h / EDGE) < 3 * DR


def test_sides_that_disagree_are_refused_first_then_arbitrated_by_the_running_estimate():
    rng = np.random.default_rng(3)
    h = 5.0
    est = SonarAltitudeEstimator(CFG)
    disagree = _row(_side(h, rng), _side(3.5, rng))  # two floors: a slope across the track
    first = est(disagree)
    assert first.reason == SIDES_DISAGREE and math.isnan(first.altitude)
    for _ in range(3):
        assert est(_row(_side(h, rng), _side(h, rng))).reason == "ok"
    later = est(disagree)
    assert later.reason == "ok" and abs(later.altitude - h) < 0.1


def test_an_outlier_is_rejected_and_held_over_until_the_floor_really_moved():
    rng = np.random.default_rng(4)
    est = SonarAltitudeEstimator(CFG, max_rejections=3)
    for _ in range(5):
        assert est(_row(_side(8.0, rng), _side(8.0, rng))).reason == "ok"
    jump = [est(_row(_side(4.0, rng), _side(4.0, rng))) for _ in range(3)]
    assert [a.reason for a in jump[:2]] == [OUTLIER, OUTLIER]
    assert all(a.held and abs(a.altitude - 8.0) < 0.1 for a in jump[:2])
    assert abs(jump[0].detected - 4.0) < 0.1
    assert jump[2].reason == "ok" and abs(jump[2].altitude - 4.0) < 0.1  # re-locked


def test_smoothing_across_pings_beats_a_single_ping():
    rng = np.random.default_rng(5)
    est = SonarAltitudeEstimator(CFG, smoothing=5)
    h = 7.0 + 0.2 * rng.standard_normal(200)  # the detections jitter ping to ping
    out = np.array([est(_row(_side(a, rng), _side(a, rng))).altitude for a in h])
    raw = np.abs(h - 7.0)
    assert np.median(np.abs(out[10:] - 7.0)) < 0.7 * np.median(raw[10:])


def test_no_return_holds_the_estimate_for_a_few_pings_then_gives_up():
    rng = np.random.default_rng(6)
    est = SonarAltitudeEstimator(CFG, max_hold=2)
    est(_row(_side(5.0, rng), _side(5.0, rng)))
    noise = _row(60 * rng.exponential(1.0, N), 60 * rng.exponential(1.0, N))
    got = [est(noise) for _ in range(3)]
    assert [a.reason for a in got] == [NO_RETURN] * 3
    assert [a.held for a in got] == [True, True, False]
    assert math.isfinite(got[1].altitude) and math.isnan(got[2].altitude)


def test_bad_rows_are_refused():
    est = SonarAltitudeEstimator(CFG)
    for bad in (np.zeros(5), np.zeros((2, 4)), np.array(["a", "b"])):
        with pytest.raises(ValueError, match="display row"):
            est(bad)


def test_select_altitude_for_each_source():
    ok = AltitudeLookup(4.0, "ok", 0.0)
    stale = AltitudeLookup(math.nan, "stale_altitude", 3.0)
    rng = np.random.default_rng(7)
    sonar = SonarAltitudeEstimator(CFG)(_row(_side(5.0, rng), _side(5.0, rng)))
    none = SonarAltitudeEstimator(CFG)(np.zeros(2 * N))
    assert select_altitude("topic", stale, None).reason == "stale_altitude"
    assert select_altitude("topic_then_sonar", ok, sonar).altitude == 4.0
    fallback = select_altitude("topic_then_sonar", stale, sonar)
    assert fallback.ok and fallback.source == "sonar" and abs(fallback.altitude - 5.0) < 0.1
    assert select_altitude("topic_then_sonar", stale, none).reason == "stale_altitude"
    assert select_altitude("sonar", None, none).reason == NO_SONAR_ALTITUDE
    with pytest.raises(ValueError, match="altitude_source must be one of"):
        select_altitude("guess", ok, sonar)


def test_altitude_source_is_a_node_parameter():
    assert validate_parameters({})["altitude_source"] == "topic_then_sonar"
    assert validate_parameters({"altitude_source": "sonar"})["altitude_source"] == "sonar"
    with pytest.raises(ConfigError, match="altitude_source must be one of topic, sonar"):
        validate_parameters({"altitude_source": "dvl"})


def test_on_the_real_survey_the_sonar_altitude_meets_its_targets(xtf_path):
    trace = trace_altitude(xtf_path)
    s = trace.summary()
    assert s["compared"] >= 450
    assert s["median_abs_error_m"] <= 0.15
    assert s["p95_abs_error_m"] <= 0.5
    # The first ping has no recorded altitude: the sonar still gives one.
    assert math.isnan(trace.recorded[0]) and math.isfinite(trace.estimate[0])


def test_range_fields_for_the_altitude_estimate_topic():
    rng = np.random.default_rng(8)
    a = SonarAltitudeEstimator(CFG)(_row(_side(5.0, rng), _side(5.0, rng)))
    f = range_fields(a, CFG, N)
    assert f["radiation_type"] == 0 and f["field_of_view"] == pytest.approx(math.radians(60))
    assert f["min_range"] < f["range"] < f["max_range"] == pytest.approx(0.5 * N * DR)
    none = SonarAltitudeEstimator(CFG)(np.zeros(2 * N))
    assert math.isnan(range_fields(none, CFG, N)["range"])
