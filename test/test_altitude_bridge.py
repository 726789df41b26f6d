"""The sonar's altitude bridged over failed first-return picks (core/altitude_bridge.py):
the robust line, the offline fixed-lag bridge, the live prediction, and a SeaBat-type survey
with the traits that make the pick fail (sim.traits.seabat_survey)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sss_canonical_ros.commands.main import main
from sss_canonical_ros.core.altitude_bridge import (
    FIT_SPAN,
    MAX_WAITING,
    AltitudeBridge,
    AltitudePredictor,
    robust_level,
)
from sss_canonical_ros.core.parameters import Parameters
from sss_canonical_ros.errors import ConfigError
from sss_canonical_ros.io.survey import Survey, SurveySource
from sss_canonical_ros.io.xtf_writer import write_survey_xtf
from sss_canonical_ros.sim import traits

# -- the robust line --------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(st.floats(1.0, 100.0), st.floats(-2.0, 2.0), st.integers(3, 40), st.floats(-5.0, 5.0))
def test_robust_level_is_exact_on_a_line(level, slope, n, at):
    t = np.linspace(-2.0, 2.0, n)
    assert robust_level(t, level + slope * t, at) == pytest.approx(level + slope * at,
                                                                    abs=1e-9 * level)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31), st.integers(20, 60), st.floats(0.0, 0.3),
       st.floats(-3.0, 3.0))
def test_robust_level_is_not_pulled_by_a_target(seed, n, share, offset):
    """Up to 30 % of the picks on a target (a wreck top, a school: 0.5 to 3 m off the floor)
    move the line by no more than the picks' own scatter."""
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(-2.0, 2.0, n))
    y = 8.0 - 0.2 * t + rng.normal(0.0, 0.03, n)
    hit = rng.choice(n, size=int(share * n), replace=False)
    y[hit] += math.copysign(0.5 + 2.5 * abs(offset) / 3.0, offset or 1.0)
    assert abs(robust_level(t, y, 0.0) - 8.0) < 0.08


def test_robust_level_of_few_points():
    assert math.isnan(robust_level(np.array([]), np.array([]), 0.0))
    assert robust_level(np.array([1.0]), np.array([4.0]), 9.0) == 4.0
    assert robust_level(np.array([1.0, 1.0]), np.array([4.0, 6.0]), 9.0) == 5.0


# -- offline: the fixed-lag bridge ------------------------------------------------------------


def _run(bridge, stamps, picks):
    out = []
    for i, (t, y) in enumerate(zip(stamps, picks, strict=True)):
        out += bridge.push(i, t, y, wants=not math.isfinite(y))
    return out + bridge.flush()


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31), st.floats(0.5, 5.0), st.sampled_from([5.0, 10.0, 40.0]))
def test_every_ping_comes_out_once_in_order_and_gaps_follow_the_floor(seed, bridge_time, rate):
    rng = np.random.default_rng(seed)
    n = 400
    stamps = np.arange(n) / rate
    truth = 10.0 + 0.05 * stamps + 0.5 * np.sin(stamps / 20.0)
    picks = truth.copy()
    gaps = rng.random(n) < 0.2
    picks[gaps] = np.nan
    out = _run(AltitudeBridge(bridge_time), stamps, picks)
    assert [k for k, _ in out] == list(range(n))  # once each, in order
    values = np.array([v for _, v in out])
    assert np.isnan(values[~gaps]).all()  # a ping with its own pick is not bridged
    bridged = gaps & np.isfinite(values)
    np.testing.assert_allclose(values[bridged], truth[bridged], atol=0.01)
    # Bridged exactly where a confident pick is within bridge_time (and there is one).
    near = np.array([np.min(np.abs(stamps[~gaps] - t)) <= bridge_time for t in stamps])
    np.testing.assert_array_equal(bridged, gaps & near)


def test_a_gap_longer_than_twice_the_time_keeps_its_middle_unbridged():
    stamps = np.arange(100) * 0.1
    picks = np.full(100, 7.0)
    picks[20:80] = np.nan  # 6 s without a pick
    values = np.array([v for _, v in _run(AltitudeBridge(2.0), stamps, picks)])
    assert np.isfinite(values[20:40]).all() and np.isfinite(values[61:80]).all()
    assert np.isnan(values[41:60]).all()


def test_the_lag_is_bounded_in_time_and_in_pings():
    bridge = AltitudeBridge(1.0)
    released = bridge.push(0, 0.0, math.nan, wants=True)
    assert released == []
    # Survey time beyond the bridge time and the fit span releases it (no pick: no value).
    released = bridge.push(1, 1.0 + FIT_SPAN + 0.01, 5.0, wants=False)
    assert [k for k, _ in released] == [0, 1] and math.isnan(released[0][1])
    bridge = AltitudeBridge(60.0)
    out = []
    for i in range(MAX_WAITING + 10):  # all at one stamp: only the count bounds the lag
        out += bridge.push(i, 0.0, math.nan, wants=True)
    assert len(out) >= 9


def test_a_target_next_to_a_gap_does_not_pull_the_bridge():
    stamps = np.arange(80) * 0.1
    truth = 9.0 - 0.1 * stamps
    picks = truth.copy()
    picks[30:34] -= 2.0  # a wreck's top just before the gap
    picks[34:46] = np.nan
    values = np.array([v for _, v in _run(AltitudeBridge(2.0), stamps, picks)])
    np.testing.assert_allclose(values[34:46], truth[34:46], atol=0.05)


# -- live: the prediction ---------------------------------------------------------------------


def test_the_live_prediction_follows_the_trend_and_stops_after_the_time():
    pred = AltitudePredictor(max_time=1.0)
    assert math.isnan(pred.predict(0.0))
    for i in range(30):
        pred.add(i * 0.1, 8.0 + 0.2 * i * 0.1)
    assert pred.predict(2.9 + 0.5) == pytest.approx(8.0 + 0.2 * 3.4, abs=1e-9)
    assert math.isnan(pred.predict(2.9 + 1.01))
    pred.add(3.0, math.nan)  # a ping without a pick changes nothing
    assert pred.predict(3.5) == pytest.approx(8.0 + 0.2 * 3.5, abs=1e-9)
    pred.add(0.5, 4.0)  # time ran back (a bag played again): the track starts afresh
    assert pred.predict(0.8) == 4.0 and math.isnan(pred.predict(3.5))


def test_the_parameter_is_declared_and_refused_when_absurd(tmp_path, capsys):
    assert Parameters.from_mapping({}).sonar_bridge_time == 2.0
    for bad in (-1.0, 61.0, math.nan):
        with pytest.raises(ConfigError, match="sonar_bridge_time"):
            Parameters.from_mapping({"sonar_bridge_time": bad})
    rows = np.full((3, 2 * 64), 100, dtype=np.uint8)
    write_survey_xtf(tmp_path / "s.xtf", rows, slant_range=20.0)
    assert main(["replay", str(tmp_path / "s.xtf"), "-o", str(tmp_path / "out"),
                 "-p", "sonar_bridge_time:=-3"]) == 1
    assert "sonar_bridge_time" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


# -- a SeaBat-type survey ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def seabat(tmp_path_factory):
    s = traits.seabat_survey()
    path = tmp_path_factory.mktemp("seabat") / "seabat.xtf"
    write_survey_xtf(path, s.rows, s.slant_range, altitudes=s.altitudes, stamps=s.stamps,
                     tilt_deg=30.0, beam_width_deg=90.0)
    return s, path


def _read(path, **params):
    alt, bridged = [], []
    with Survey(SurveySource(path, {"altitude_source": "sonar", **params})) as survey:
        for p in survey:
            alt.append(p.altitude if p.ok else math.nan)
            bridged.append(p.altitude_bridged)
    return np.array(alt), np.array(bridged)


def test_the_seabat_survey_has_its_traits(seabat):
    s, _ = seabat
    runs = [g.stop - g.start for g in s.gaps]
    assert max(runs) == 15 and sum(runs) >= 150 and s.rows.dtype == np.uint8
    assert s.rows.shape == (1033, 2048)


def test_bridging_writes_the_seabat_survey_within_the_targets(seabat):
    s, path = seabat
    before, _ = _read(path, sonar_bridge_time=0.0)
    after, bridged = _read(path)
    # Without the bridge the failed picks are skipped: below the 95 % target.
    assert np.isfinite(before).mean() < 0.95
    assert np.isfinite(after).mean() >= 0.95
    err = np.abs(after - s.altitudes)[np.isfinite(after)]
    assert np.median(err) <= 0.35 and np.median(err / s.altitudes[np.isfinite(after)]) <= 0.02
    assert np.percentile(err, 95) <= 0.8
    # Every ping of a run of aerated water is bridged, close to the floor, but inside the
    # school: 3 s of picks on it around the gap are the only picks there are (a limit).
    school = s.targets[0]
    for gap in s.gaps:
        assert bridged[gap].all()
        if gap.stop < school.start or gap.start > school.stop:
            assert np.abs(after[gap] - s.altitudes[gap]).max() < 0.3, gap
    # Accepted picks are left as the estimator gave them.
    same = ~bridged & np.isfinite(before)
    np.testing.assert_array_equal(after[same], before[same])


def test_the_replay_summary_counts_the_bridged_pings(seabat, tmp_path, capsys):
    _, path = seabat
    assert main(["replay", str(path), "-o", str(tmp_path / "out"),
                 "-p", "altitude_source:=sonar"]) == 0
    out = capsys.readouterr().out
    assert "written 1033, skipped 0" in out
    line = next(x for x in out.splitlines() if x.startswith("altitude"))
    n = int(line.split("(")[1].split()[0])
    assert n >= 150 and "bridged over failed picks" in line
