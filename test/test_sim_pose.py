"""The simulator's pose: lines in any heading, roll and pitch, /odom in the bags, and every
canonical bin's world position against its ground truth (docs/spec.md section 6.1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sss_canonical_ros.core import canonicalize
from sss_canonical_ros.core.pose import column_world_positions
from sss_canonical_ros.errors import SimulationError
from sss_canonical_ros.io.bags import open_bag
from sss_canonical_ros.io.parameter_file import load_parameter_file
from sss_canonical_ros.io.survey import SurveySource
from sss_canonical_ros.replay import replay
from sss_canonical_ros.sim import SurveyOptions, simulate_survey, write_survey
from sss_canonical_ros.sim.options import survey_to_world
from sss_canonical_ros.sim.survey import canonical_config

OPTIONS = SurveyOptions(lines=2, pings=80, samples=400, slant_range=20.0, line_spacing=12.0,
                        altitudes=(5.0, 7.0), blocks=4, heading_deg=237.0,
                        origin_east=512_000.0, origin_north=5_365_000.0,
                        roll_amplitude_deg=5.0, roll_period_s=3.0, pitch_amplitude_deg=2.0,
                        ground_resolution=0.1, seed=3)


@pytest.fixture(scope="module")
def posed_survey(tmp_path_factory):
    out = tmp_path_factory.mktemp("posed")
    survey = simulate_survey(OPTIONS)
    write_survey(survey, out, pairs=False, bin_truth=True)
    return survey, out


def test_survey_frame_to_world():
    # Heading north: along the lines is north, starboard (across +) is east.
    opts = OPTIONS.replace(heading_deg=0.0, origin_east=10.0, origin_north=20.0)
    e, n = survey_to_world(opts, np.array([3.0, 0.0]), np.array([0.0, 2.0]))
    assert e.tolist() == pytest.approx([10.0, 12.0]) and n.tolist() == pytest.approx([23.0, 20.0])
    with pytest.raises(SimulationError, match="roll_amplitude_deg"):
        OPTIONS.replace(roll_amplitude_deg=30.0)


def test_bags_carry_odometry_at_half_the_ping_rate(posed_survey):
    survey, out = posed_survey
    with open_bag(out / "bags" / "line_1") as bag:
        topics = {t: i.msgtype for t, i in bag.topics.items()}
        assert topics["/odom"] == "nav_msgs/msg/Odometry"
        odom = [m.message for m in bag.messages(["/odom"])]
    assert len(odom) == OPTIONS.pings // 2 + 1 and odom[0].header.frame_id == "map"
    truth = np.load(out / "truth" / "line_1.npz")
    assert odom[1].pose.pose.position.x == pytest.approx(truth["east"][2])
    assert odom[1].pose.pose.position.y == pytest.approx(truth["north"][2])
    params = load_parameter_file(out / "params.yaml")
    assert params["pose_topic"] == "/odom" and params["pose_type"] == "odometry"


def test_replayed_bins_lie_on_their_truth(posed_survey, tmp_path):
    survey, out = posed_survey
    params = load_parameter_file(out / "params.yaml")
    for line in survey.lines:
        i = line.index
        s = replay(SurveySource(out / "bags" / f"line_{i}", params), tmp_path / f"c{i}",
                   npz=tmp_path / f"c{i}.npz")
        assert s.poses_written == OPTIONS.pings and s.pings_without_pose == 0
        z = np.load(tmp_path / f"c{i}.npz")
        truth = np.load(out / "truth" / f"line_{i}.npz")
        assert str(z["crs"]) == "map"
        east, north = column_world_positions(z["position"][:, 0], z["position"][:, 1],
                                             z["heading_deg"], z["display_offsets"])
        assert east.shape == truth["bin_east"].shape == (OPTIONS.pings, 2 * 200)
        error = np.hypot(east - truth["bin_east"], north - truth["bin_north"])
        assert error.max() < 0.1 * OPTIONS.ground_resolution, error.max()
        # The attitude came through, interpolated between the 5 Hz fixes: a chord of the 3 s
        # sinusoid misses it by at most A w^2 (dt / 2)^2 / 2 = 0.11 deg between fixes.
        omega = 2 * math.pi / OPTIONS.roll_period_s
        chord = OPTIONS.roll_amplitude_deg * omega**2 * (0.1 ** 2) / 2
        assert np.abs(z["roll_deg"] - truth["roll_deg"]).max() <= chord + 1e-9
        assert np.abs(z["roll_deg"][::2] - truth["roll_deg"][::2]).max() < 1e-9  # at the fixes
        assert np.abs(z["pitch_deg"] - truth["pitch_deg"]).max() < 0.05
        assert z["heading_deg"] == pytest.approx(np.full(OPTIONS.pings, 237.0))


def _recovery_error(survey, rows):
    """Median |canonical / (gain x reflectivity) - 1| per ping and side: 0 when the transform
    takes out exactly what the forward model put in (bins and map cells are both 0.05 m)."""
    from sss_canonical_ros.sim.forward import side_cells

    line, opts = survey.lines[0], survey.options
    m = rows.shape[1] // 2
    column = survey.seafloor.column_of(line.offset)
    out = np.empty((rows.shape[0], 2))
    for side in (0, 1):
        refl, _ = side_cells(survey.seafloor, column, side, m)
        values = rows[:, :m][:, ::-1] if side == 0 else rows[:, m:]  # near to far
        with np.errstate(invalid="ignore"):
            err = np.abs(values / (survey.gain * refl[: rows.shape[0]]) - 1.0)
        out[:, side] = np.nanmedian(err, axis=1)
    assert opts.map_resolution == opts.ground_resolution
    return out


def test_the_rolled_beam_is_what_the_transform_takes_out():
    # No speckle, no blocks: with the roll the correction gives back the reflectivity map on
    # both sides at every roll; the level model leaves a roll-dependent error.
    opts = SurveyOptions(lines=1, pings=40, samples=800, slant_range=40.0, altitudes=(8.0,),
                         altitude_profile="constant", blocks=0, speckle_looks=0.0,
                         roll_amplitude_deg=5.0, roll_period_s=2.0, encoding="32FC1")
    survey = simulate_survey(opts)
    line = survey.lines[0]
    cfg = canonical_config(opts)
    rolled = _recovery_error(survey, canonicalize(line.raw, line.altitudes, cfg,
                                                  roll=line.rolls_deg))
    level = _recovery_error(survey, canonicalize(line.raw, line.altitudes, cfg))
    tilted = np.abs(line.rolls_deg) > 3.0
    # What is left with the roll is the level survey's own residual (the noise floor, samples
    # straddling cells): 1.5 % mean, 2.1 % at most, measured.
    assert rolled.max() < 0.03
    assert level[tilted].min() > 3.0 * rolled.max()
    assert not math.isnan(float(level.max()))
