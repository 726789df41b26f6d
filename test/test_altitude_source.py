"""altitude_source in replay: the sonar's own altitude, alone or where the topic has none."""

from __future__ import annotations

import numpy as np
import pytest

from sss_canonical_ros.core import CanonicalConfig
from sss_canonical_ros.core.bottom import SonarAltitudeEstimator
from sss_canonical_ros.io.survey import SurveySource
from sss_canonical_ros.io.xtf import read_xtf
from sss_canonical_ros.replay import replay


@pytest.mark.parametrize("source", ["sonar", "topic_then_sonar"])
def test_replay_takes_the_sonar_altitude(xtf_path, tmp_path, source):
    npz = tmp_path / "c.npz"
    summary = replay(SurveySource(xtf_path, {"altitude_source": source}), tmp_path / "bag",
                     npz=npz)
    pings = list(read_xtf(xtf_path))
    # The first ping's altitude is 0 ("unknown") in the file: only the sonar can place it.
    assert summary.pings_read == 461 and summary.pings_written == 461
    assert summary.sonar_altitudes == (461 if source == "sonar" else 1)
    estimator = SonarAltitudeEstimator(
        CanonicalConfig(slant_resolution=pings[0].slant_resolution, ground_resolution=0.05)
    )
    expected = np.array([estimator(p.row, p.pitch).altitude for p in pings])
    got = np.load(npz)["altitudes"]
    if source == "sonar":
        np.testing.assert_allclose(got, expected)
    else:
        recorded = np.array([p.altitude for p in pings])
        np.testing.assert_allclose(got[1:], recorded[1:])
        assert got[0] == pytest.approx(expected[0])


def test_topic_alone_skips_the_ping_without_altitude(xtf_path, tmp_path):
    summary = replay(SurveySource(xtf_path, {"altitude_source": "topic"}), tmp_path / "bag")
    assert summary.pings_written == 460 and summary.skipped["no_altitude"] == 1
    assert summary.sonar_altitudes == 0
