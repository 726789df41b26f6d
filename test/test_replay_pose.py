"""Replay with poses: the npz keys and /sss/canonical_pose (docs/spec.md section 6.1)."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
import yaml

from sss_canonical_ros.core import canonicalize
from sss_canonical_ros.core.parameters import config_from_parameters, validate_parameters
from sss_canonical_ros.core.pose import angles_to_quaternion, quaternion_to_angles
from sss_canonical_ros.errors import BagError
from sss_canonical_ros.io.bags import BagWriter, open_bag
from sss_canonical_ros.io.pings import ping_image_fields
from sss_canonical_ros.io.survey import SurveySource
from sss_canonical_ros.replay import replay

T0_NS = 1_700_000_000_000_000_000


def _bag(path, n_pings=20, n=150, pose_from=0.0, frames=("map",)):
    """Pings at 10 Hz with altitude, and Odometry at 5 Hz from ``pose_from`` s on."""
    rng = np.random.default_rng(2)
    rows = rng.integers(0, 4000, (n_pings, 2 * n)).astype(np.uint16)
    nav = []
    with BagWriter(path) as bag:
        for i in range(n_pings):
            t = T0_NS + i * 100_000_000
            bag.write_float32("/altitude", t, 5.0)
            if i % 2 == 0 and i * 0.1 >= pose_from:
                k = len(nav)
                pose = (10.0 + k, 20.0 - 2 * k, (355.0 + 3 * k) % 360.0, 2.0 - 0.5 * k, 0.5)
                nav.append((t, pose))
                bag.write_odometry("/odom", t, t, frames[k % len(frames)], "base",
                                   pose[0], pose[1], angles_to_quaternion(*pose[2:]))
            bag.write_image("/sss/raw", t, t, "sss", ping_image_fields(rows[i], "mono16"))
    return rows, nav


def test_bag_pose_topic_to_npz_and_canonical_pose(tmp_path):
    rows, nav = _bag(tmp_path / "in", pose_from=0.35)
    params = {"slant_resolution": 0.05, "ground_resolution": 0.05, "pose_topic": "odom",
              "max_pose_age": 0.15, "lambertian_law": "cos2"}  # compared ping by ping
    s = replay(SurveySource(tmp_path / "in", params), tmp_path / "out", npz=tmp_path / "c.npz")
    z = np.load(tmp_path / "c.npz")
    assert str(z["crs"]) == "map" and z["position"].shape == (20, 2)
    # Pings before the first fix have no pose; pose every 0.2 s from 0.4 s on.
    no_pose = np.isnan(z["position"][:, 0])
    assert no_pose[:4].all() and not no_pose[4:].any()
    assert s.pings_without_pose == 4 and s.poses_written == 16
    assert all(np.isnan(z[k][:4]).all() for k in ("heading_deg", "roll_deg", "pitch_deg"))
    # Ping 5 (0.5 s) lies halfway between fixes 0 and 1: heading 355 -> 358, x 10 -> 11.
    assert z["position"][5] == pytest.approx((10.5, 19.0))
    assert z["heading_deg"][5] == pytest.approx(356.5)
    assert z["roll_deg"][5] == pytest.approx(1.75) and z["pitch_deg"][5] == pytest.approx(0.5)
    # The rows took those rolls; the pings without pose are level.
    cfg = config_from_parameters(validate_parameters(params))
    np.testing.assert_allclose(z["canonical"][5], canonicalize(rows[5], 5.0, cfg, roll=1.75),
                               rtol=1e-6, equal_nan=True)
    np.testing.assert_array_equal(z["canonical"][1], canonicalize(rows[1], 5.0, cfg))
    with open_bag(tmp_path / "out") as bag:
        poses = list(bag.messages(["/sss/canonical_pose"]))
    assert len(poses) == 16
    stamps = [m.message.header.stamp.sec * 10**9 + m.message.header.stamp.nanosec for m in poses]
    assert stamps == list(z["stamps_ns"][4:])
    m = poses[1].message  # ping 5
    q = m.pose.orientation
    angles = quaternion_to_angles(q.x, q.y, q.z, q.w)
    assert m.header.frame_id == "map" and (m.pose.position.x, m.pose.position.y) == (10.5, 19.0)
    assert [float(a) for a in angles] == pytest.approx([356.5, 1.75, 0.5])


def test_use_attitude_false_keeps_the_level_model(tmp_path):
    rows, _ = _bag(tmp_path / "in")
    params = {"slant_resolution": 0.05, "ground_resolution": 0.05, "pose_topic": "/odom",
              "use_attitude": False, "lambertian_law": "cos2"}  # compared ping by ping
    replay(SurveySource(tmp_path / "in", params), tmp_path / "out", npz=tmp_path / "c.npz")
    z = np.load(tmp_path / "c.npz")
    cfg = config_from_parameters(validate_parameters(params))
    assert np.isfinite(z["roll_deg"]).all()  # the pose is there...
    np.testing.assert_array_equal(z["canonical"], canonicalize(rows, 5.0, cfg))  # ...unused


def test_without_pose_topic_the_keys_are_nan(tmp_path):
    _bag(tmp_path / "in")
    replay(SurveySource(tmp_path / "in", {"slant_resolution": 0.05}), tmp_path / "out",
           npz=tmp_path / "c.npz")
    z = np.load(tmp_path / "c.npz")
    assert str(z["crs"]) == "" and np.isnan(z["position"]).all()
    with open_bag(tmp_path / "out") as bag:
        assert "/sss/canonical_pose" not in bag.topics


def test_poses_in_another_frame_are_ignored_and_counted(tmp_path):
    _bag(tmp_path / "in", frames=("map", "odom"))
    s = replay(SurveySource(tmp_path / "in", {"slant_resolution": 0.05, "pose_topic": "/odom"}),
               tmp_path / "out")
    assert s.crs == "map" and s.pose_ignored == 5
    assert any("5 pose samples ignored" in line for line in s.lines())


def test_a_pose_stamped_far_after_its_log_time_is_ignored_and_counted(tmp_path):
    rows, _ = _bag(tmp_path / "in")
    with BagWriter(tmp_path / "in2") as bag:
        for i in range(10):
            t = T0_NS + i * 100_000_000
            bag.write_float32("/altitude", t, 5.0)
            stamp = t + (3600 * 10**9 if i == 3 else 0)  # an hour ahead of its log time
            bag.write_odometry("/odom", t, stamp, "map", "base", float(i), 0.0,
                               angles_to_quaternion(90.0))
            bag.write_image("/sss/raw", t, t, "sss", ping_image_fields(rows[i], "mono16"))
    s = replay(SurveySource(tmp_path / "in2", {"slant_resolution": 0.05, "pose_topic": "/odom"}),
               tmp_path / "out", npz=tmp_path / "c.npz")
    z = np.load(tmp_path / "c.npz")
    assert s.pose_ignored == 1 and s.pings_without_pose == 0
    assert z["position"][3] == pytest.approx((3.0, 0.0))  # between its neighbours, not shadowed


def test_missing_or_wrong_pose_topic_is_refused(tmp_path):
    _bag(tmp_path / "in")
    with pytest.raises(BagError, match="pose topic /nav is not in the bag"):
        replay(SurveySource(tmp_path / "in", {"pose_topic": "/nav"}), tmp_path / "a")
    with pytest.raises(BagError, match="has type std_msgs/msg/Float32"):
        replay(SurveySource(tmp_path / "in", {"pose_topic": "/altitude"}), tmp_path / "b")


def test_xtf_replay_pose_is_the_navigation_record(tmp_path, xtf_path):
    import pyxtf
    from pyproj import Proj, Transformer

    # the 460 pings with a recorded altitude
    s = replay(SurveySource(xtf_path, {"altitude_source": "topic"}), tmp_path / "out",
               npz=tmp_path / "c.npz")
    z = np.load(tmp_path / "c.npz")
    assert str(z["crs"]) == "EPSG:32619" and s.poses_written == s.pings_written == 460
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        records = list(pyxtf.xtf_read_gen(str(xtf_path), types=[pyxtf.XTFHeaderType.sonar]))[1:]
    by_stamp = {}
    for r in records:
        t = (int(np.datetime64(f"{r.Year:04d}-{r.Month:02d}-{r.Day:02d}T{r.Hour:02d}:"
                               f"{r.Minute:02d}:{r.Second:02d}", "ns").astype(np.int64))
             + r.HSeconds * 10_000_000)
        by_stamp.setdefault(t, r)
    to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32619", always_xy=True)
    proj = Proj("EPSG:32619")
    for k in (0, 57, 300, 459):
        r = by_stamp[int(z["stamps_ns"][k])]
        if r.SensorXcoordinate == 0:
            continue
        e, n = to_utm.transform(r.SensorXcoordinate, r.SensorYcoordinate)
        assert z["position"][k] == pytest.approx((e, n), abs=1e-3)
        gamma = proj.get_factors(r.SensorXcoordinate, r.SensorYcoordinate).meridian_convergence
        assert (z["heading_deg"][k] + gamma) % 360 == pytest.approx(r.SensorHeading, abs=1e-3)
        assert z["roll_deg"][k] == pytest.approx(r.SensorRoll, abs=1e-5)
        assert z["pitch_deg"][k] == pytest.approx(-r.SensorPitch, abs=1e-5)
    assert not math.isnan(float(z["roll_deg"].min()))


def _canonical_pose_frames(path) -> set[str]:
    with open_bag(path) as bag:
        return {m.message.header.frame_id for m in bag.messages(["/sss/canonical_pose"])}


def _pose_metadata(path) -> dict:
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return json.loads(info["custom_data"]["sss_canonical.pose"])


def test_xtf_poses_go_out_in_world_frame_with_the_crs_in_the_metadata_and_npz(tmp_path,
                                                                               xtf_path):
    # The XTF's navigation is UTM: its canonical poses carried "EPSG:32619" as frame id, which
    # no TF tree knows. They go out in world_frame; the CRS stays in the NPZ and the metadata.
    replay(xtf_path, tmp_path / "out", npz=tmp_path / "c.npz")
    assert _canonical_pose_frames(tmp_path / "out") == {"map"}
    assert _pose_metadata(tmp_path / "out") == {"crs": "EPSG:32619", "frame_id": "map"}
    z = np.load(tmp_path / "c.npz")
    assert str(z["crs"]) == "EPSG:32619" and str(z["pose_frame_id"]) == "map"
    replay(SurveySource(xtf_path, {"world_frame": "utm"}), tmp_path / "utm")
    assert _canonical_pose_frames(tmp_path / "utm") == {"utm"}
    assert _pose_metadata(tmp_path / "utm")["frame_id"] == "utm"


def test_bag_poses_keep_a_tf_frame_and_lose_a_crs_frame_id(tmp_path):
    rows, _ = _bag(tmp_path / "in")  # Odometry in frame "map"
    replay(SurveySource(tmp_path / "in", {"slant_resolution": 0.05, "pose_topic": "/odom",
                                          "world_frame": "utm"}), tmp_path / "out")
    assert _canonical_pose_frames(tmp_path / "out") == {"map"}
    assert _pose_metadata(tmp_path / "out") == {"crs": "map", "frame_id": "map"}
    # Poses whose frame id is a CRS (as import-xtf and the simulator write): world_frame.
    with BagWriter(tmp_path / "in2") as bag:
        for i in range(10):
            t = T0_NS + i * 100_000_000
            bag.write_float32("/altitude", t, 5.0)
            bag.write_odometry("/odom", t, t, "EPSG:32633", "base", 4e5 + i, 6e6,
                               angles_to_quaternion(90.0))
            bag.write_image("/sss/raw", t, t, "sss", ping_image_fields(rows[i], "mono16"))
    replay(SurveySource(tmp_path / "in2", {"slant_resolution": 0.05, "pose_topic": "/odom"}),
           tmp_path / "out2", npz=tmp_path / "c.npz")
    assert _canonical_pose_frames(tmp_path / "out2") == {"map"}
    assert _pose_metadata(tmp_path / "out2") == {"crs": "EPSG:32633", "frame_id": "map"}
    assert str(np.load(tmp_path / "c.npz")["crs"]) == "EPSG:32633"
