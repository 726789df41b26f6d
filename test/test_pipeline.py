"""core.pipeline: the one place that decides a ping's slant resolution, altitude and transform,
and the proof that every adapter takes its decision (replay and map-keypoints agree)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sss_canonical_ros.core import CanonicalConfig, CanonicalTransform
from sss_canonical_ros.core.altitude import AltitudeLookup
from sss_canonical_ros.core.enums import AltitudeSource
from sss_canonical_ros.core.pipeline import PingPipeline, TransformSet
from sss_canonical_ros.evaluation.keypoints import ping_geometry
from sss_canonical_ros.io.survey import SurveySource
from sss_canonical_ros.replay import replay

OK_5M = AltitudeLookup(5.0, "ok", 0.0)
NONE = AltitudeLookup(math.nan, "no_altitude", math.nan)


def _ping(n: int = 400, altitude: float = 5.0, dr: float = 0.05) -> np.ndarray:
    """A display row with a water column up to ``altitude`` and a bright seafloor after it."""
    r = (np.arange(n) + 0.5) * dr
    side = np.where(r < altitude, 2.0, 200.0)
    side[:3] = 4000.0  # the transmit pulse
    return np.concatenate([side[::-1], side]).astype(np.float32)


def test_slant_resolution_is_the_parameter_when_given_else_the_input_s_else_the_default():
    given = PingPipeline({"slant_resolution": 0.04})
    assert given.slant_resolution(0.02) == 0.04 and given.slant_resolution_from(0.02) == "parameter"
    carried = PingPipeline({})
    assert carried.slant_resolution(0.02) == 0.02 and carried.slant_resolution_from(0.02) == "input"
    assert carried.slant_resolution(None) == 0.03
    assert carried.slant_resolution_from(None) == "default"
    forced = PingPipeline({}, fixed_slant_resolution=True)
    assert forced.slant_resolution(0.02) == 0.03


@pytest.mark.parametrize("source", list(AltitudeSource))
def test_each_altitude_source_decides_as_documented(source):
    pipe = PingPipeline({"altitude_source": source.value, "slant_resolution": 0.05})
    row = _ping()
    with_topic = pipe.decide(row, OK_5M)
    without = pipe.decide(row, NONE)
    if source is AltitudeSource.TOPIC:
        assert with_topic.ok and with_topic.altitude == 5.0 and with_topic.sonar is None
        assert not without.ok and without.reason == "no_altitude"
        return
    assert with_topic.sonar is not None and without.sonar is not None  # it ran on both pings
    if source is AltitudeSource.TOPIC_THEN_SONAR:
        assert with_topic.altitude == 5.0 and with_topic.source is AltitudeSource.TOPIC
    else:
        assert with_topic.source is AltitudeSource.SONAR
        assert with_topic.altitude == with_topic.sonar.altitude
    assert without.ok and without.source is AltitudeSource.SONAR
    assert without.altitude == without.sonar.altitude and math.isfinite(without.altitude)
    assert without.topic_altitude != without.topic_altitude  # NaN: the topic had none
    assert with_topic.topic_altitude == 5.0


def test_the_pitch_reaches_the_sonar_estimate():
    level = PingPipeline({"altitude_source": "sonar", "slant_resolution": 0.05})
    pitched = PingPipeline({"altitude_source": "sonar", "slant_resolution": 0.05})
    a = level.decide(_ping(), None).altitude
    b = pitched.decide(_ping(), None, pitch_deg=20.0).altitude
    assert b == pytest.approx(a * math.cos(math.radians(20.0)))


def test_one_grid_for_every_slant_resolution_of_a_run():
    cfg = CanonicalConfig(slant_resolution=0.05, ground_resolution=0.1)
    ts = TransformSet(cfg)
    rows = np.tile(_ping(), (3, 1))
    alts = np.full(3, 5.0)
    first = ts(rows, alts, 0.05)
    other = ts(rows, alts, 0.04)  # a shorter range: still the first ping's grid
    assert first.shape == other.shape == (3, 2 * ts.grid.n_bins)
    alone = CanonicalTransform(cfg.replace(slant_resolution=0.04), grid=ts.grid)(rows, alts)
    np.testing.assert_array_equal(other, alone)


@pytest.mark.parametrize("source", [s.value for s in AltitudeSource])
def test_map_keypoints_and_replay_agree_on_every_ping_altitude(source, xtf_path, tmp_path):
    params = {"altitude_source": source}
    geometry = ping_geometry(SurveySource(xtf_path, params))
    summary = replay(SurveySource(xtf_path, params), tmp_path / "out", npz=tmp_path / "c.npz")
    written = np.load(tmp_path / "c.npz")["altitudes"]
    mapped = geometry.altitude[np.isfinite(geometry.altitude)]
    assert summary.pings_written == written.size == mapped.size > 400
    np.testing.assert_array_equal(mapped, written)  # the same decision, to the bit
