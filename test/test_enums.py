"""The package's closed sets are enums (core/enums.py), and their text is the plain value
wherever it is written: diagnostics, summaries, JSON, GeoTIFF tags, the simulator's YAML."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from sss_canonical_ros.core.altitude import AltitudeBuffer
from sss_canonical_ros.core.bottom import select_altitude
from sss_canonical_ros.core.enums import (
    SKIP_REASONS,
    AltitudeSource,
    DiagnosticLevel,
    Law,
    PingStatus,
    PoseStatus,
)
from sss_canonical_ros.core.pipeline import PingPipeline
from sss_canonical_ros.core.pose import PoseBuffer
from sss_canonical_ros.core.stats import PingStats
from sss_canonical_ros.errors import SimulationError
from sss_canonical_ros.mosaic.accumulate import Blend
from sss_canonical_ros.replay.summary import ReplaySummary
from sss_canonical_ros.sim.options import SurveyOptions

ROOT = Path(__file__).resolve().parents[1]


def test_the_skip_reasons_are_the_ones_the_contract_lists():
    # docs/spec.md section 3, the /diagnostics row, names every skip reason in order.
    spec = (ROOT / "docs" / "spec.md").read_text()
    row = next(line for line in spec.splitlines() if line.startswith("| `/diagnostics`"))
    listed = re.findall(r"`([a-z_]+)`", row.split("skipped by reason", 1)[1].split(")")[0])
    assert listed == [str(r) for r in SKIP_REASONS]
    assert all(isinstance(r, PingStatus) and r.skipped for r in SKIP_REASONS)
    assert not PingStatus.OK.skipped and PingStatus.OK not in SKIP_REASONS


def test_every_stage_answers_with_a_member():
    altitudes = AltitudeBuffer(max_age=1.0)
    assert altitudes.at(1.0).reason is PingStatus.NO_ALTITUDE
    altitudes.add(1.0, 5.0)
    assert altitudes.at(1.5).reason is PingStatus.OK
    assert altitudes.at(9.0).reason is PingStatus.STALE_ALTITUDE
    poses = PoseBuffer(max_age=1.0)
    assert poses.at(1.0).reason is PoseStatus.NO_POSE
    choice = select_altitude("topic", altitudes.at(9.0), None)
    assert choice.reason is PingStatus.STALE_ALTITUDE and choice.source is AltitudeSource.TOPIC
    pipe = PingPipeline({"altitude_source": "sonar", "slant_resolution": 0.05})
    d = pipe.decide(np.zeros(400), None)
    assert d.reason is PingStatus.NO_SONAR_ALTITUDE and d.source is AltitudeSource.SONAR
    assert d.pose_reason is PoseStatus.NO_POSE


def test_diagnostics_and_summaries_read_as_the_plain_values():
    stats = PingStats()
    assert stats.report().level is DiagnosticLevel.OK
    stats.count_in()
    stats.count_skip(PingStatus.STALE_ALTITUDE, "ping at 3.000 s")
    report = stats.report()
    assert report.level is DiagnosticLevel.ERROR and report.level == "error"
    assert report.values["skipped_stale_altitude"] == "1"
    assert report.values["last_skip"] == "stale_altitude: ping at 3.000 s"
    with pytest.raises(ValueError, match="skip reason must be one of bad_message, "):
        stats.count_skip("tired")  # type: ignore[arg-type]
    summary = ReplaySummary(pings_read=3)
    summary.skipped[PingStatus.OVERSIZED_GRID] += 2
    assert "oversized_grid 2" in "\n".join(summary.lines())
    # JSON writes a member as its value, keys too.
    assert json.dumps({PingStatus.BAD_MESSAGE: Law.COS2}) == '{"bad_message": "cos2"}'


def test_blend_and_the_simulated_law_are_enums_that_write_plain_text():
    assert Blend("nearest") is Blend.NEAREST and f"{Blend.WEIGHTED}" == "weighted"
    opts = SurveyOptions(lines=1, pings=10, samples=64, law="cot")
    assert opts.law is Law.COT
    with pytest.raises(SimulationError, match="law must be one of none, cos, cos2, cot"):
        SurveyOptions(lines=1, pings=10, samples=64, law="adaptive")
    from sss_canonical_ros.batch.mosaic import MosaicOptions

    assert MosaicOptions("m.tif", 1.0, blend="nearest").blend is Blend.NEAREST  # type: ignore[arg-type]


def test_the_simulators_survey_yaml_holds_the_law_as_text(tmp_path):
    from sss_canonical_ros.sim import simulate_survey, write_survey

    survey = simulate_survey(SurveyOptions(lines=1, pings=20, samples=64, law="cos",
                                           seed=3))
    write_survey(survey, tmp_path / "sim", pairs=False)
    doc = yaml.safe_load((tmp_path / "sim" / "survey.yaml").read_text())
    assert doc["options"]["law"] == "cos" and type(doc["options"]["law"]) is str
    assert math.isfinite(doc["intensity_gain"])
