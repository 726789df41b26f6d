"""ROS-native outputs of the node over real DDS (docs/spec.md sections 3, 6.1): the canonical
row as a PointCloud2 in the ping's frame, and canonical poses in a TF frame, never a CRS."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rclpy")

from geometry_msgs.msg import PoseStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from node_harness import (  # noqa: E402
    RELIABLE,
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
from sensor_msgs.msg import PointCloud2, PointField  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

from sss_canonical_ros.core.geometry import GroundGrid  # noqa: E402

pytestmark = pytest.mark.ros

N_SAMPLES = 150
RES = 0.1


def _cloud_points(msg: PointCloud2) -> np.ndarray:
    """``(width, 4)`` x, y, z, intensity of a cloud laid out as the node documents it."""
    assert [(f.name, f.offset, f.datatype, f.count) for f in msg.fields] == [
        ("x", 0, PointField.FLOAT32, 1), ("y", 4, PointField.FLOAT32, 1),
        ("z", 8, PointField.FLOAT32, 1), ("intensity", 12, PointField.FLOAT32, 1)]
    assert msg.point_step == 16 and msg.row_step == 16 * msg.width and msg.height == 1
    assert msg.is_dense and not msg.is_bigendian
    return np.frombuffer(bytes(msg.data), "<f4").reshape(msg.width, 4)


def test_each_canonical_ping_as_a_cloud_in_the_sonar_frame_then_turned_off() -> None:
    ns = "/cloudy"
    params = {"slant_resolution": RES, "ground_resolution": RES, "altitude_type": "range",
              "altitude_source": "topic",
              **reliable_inputs(f"{ns}/sss/raw", f"{ns}/altitude")}
    rng = np.random.default_rng(8)
    with running(ns, params) as (node, probe, executor):
        clouds: list[PointCloud2] = []
        probe.create_subscription(PointCloud2, "sss/canonical/cloud", clouds.append, RELIABLE)
        wait_for(executor, lambda: probe.count_publishers(f"{ns}/sss/canonical/cloud") > 0,
                 10.0, "the cloud publisher")
        altitudes = [4.0, 6.5, 9.0]
        for i, h in enumerate(altitudes):
            probe.send_range(100.0 + i, h)
            executor.spin_once(timeout_sec=0.02)
            probe.ping_pub.publish(ping_image(
                rng.uniform(1.0, 50.0, 2 * N_SAMPLES).astype(np.float32), 100.0 + i,
                frame_id="sidescan_link"))
            wait_for(executor, lambda i=i: len(clouds) == i + 1, 10.0, f"cloud {i + 1}")
        wait_for(executor, lambda: len(probe.canonical) == 3, 5.0, "3 canonical pings")
        # Turned off at run time: the canonical pings go on, the clouds stop.
        assert node.set_parameters([Parameter("publish_cloud", value=False)])[0].successful
        probe.send_range(103.0, 5.0)
        executor.spin_once(timeout_sec=0.02)
        probe.ping_pub.publish(ping_image(np.full(2 * N_SAMPLES, 9.0, np.float32), 103.0))
        wait_for(executor, lambda: len(probe.canonical) == 4, 10.0, "the 4th canonical ping")
        executor.spin_once(timeout_sec=0.2)
        assert len(clouds) == 3

    grid = GroundGrid(n_bins=N_SAMPLES, resolution=RES)  # the first ping's slant range
    port_positive = -grid.display_offsets
    for cloud, image, h in zip(clouds, probe.canonical[:3], altitudes, strict=True):
        assert cloud.header.frame_id == "sidescan_link"
        assert stamp_of(cloud) == stamp_of(image)
        row = image_array(image)[0]
        finite = np.isfinite(row)
        assert 0 < finite.sum() < row.size  # the nadir zone is left out
        points = _cloud_points(cloud)
        assert points.shape[0] == finite.sum()
        np.testing.assert_array_equal(points[:, 0], 0.0)
        np.testing.assert_allclose(points[:, 1], port_positive[finite], rtol=1e-6)
        np.testing.assert_array_equal(points[:, 2], np.float32(-h))
        np.testing.assert_array_equal(points[:, 3], row[finite])
        # REP 103: the port half of the row (its first m bins) is at positive y.
        assert (points[:, 1][np.flatnonzero(finite) < N_SAMPLES] > 0).all()


def _odometry(stamp: float, frame: str, x: float) -> Odometry:
    msg = Odometry(header=Header(stamp=to_time(stamp), frame_id=frame), child_frame_id="base")
    msg.pose.pose.position.x, msg.pose.pose.position.y = x, 5_000_000.0
    msg.pose.pose.orientation.w = 1.0
    return msg


def test_poses_named_by_a_crs_go_out_in_world_frame() -> None:
    ns = "/framed"
    params = {"slant_resolution": RES, "ground_resolution": RES, "altitude_type": "range",
              "altitude_source": "topic", "pose_topic": "odom", "max_pose_age": 5.0,
              **reliable_inputs(f"{ns}/sss/raw", f"{ns}/altitude", f"{ns}/odom")}
    rng = np.random.default_rng(9)
    with running(ns, params) as (node, probe, executor):
        odom_pub = probe.create_publisher(Odometry, "odom", RELIABLE)
        poses: list[PoseStamped] = []
        probe.create_subscription(PoseStamped, "sss/canonical_pose", poses.append, RELIABLE)
        wait_for(executor, lambda: odom_pub.get_subscription_count() > 0 and
                 probe.count_publishers(f"{ns}/sss/canonical_pose") > 0, 10.0, "pose topics")
        # An imported XTF's navigation names its frame by its CRS: not a TF frame.
        for i in range(4):
            odom_pub.publish(_odometry(200.0 + i, "EPSG:32619", 330_000.0 + i))
            probe.send_range(200.0 + i, 6.0)
        latest_diagnostics(executor, probe,
                           lambda d: d["altitudes_in"] == "4" and d["poses_in"] == "4")
        for i, world in enumerate(["", "utm"]):
            if world:
                assert node.set_parameters([Parameter("world_frame", value=world)])[0].successful
            executor.spin_once(timeout_sec=0.05)
            probe.ping_pub.publish(ping_image(
                rng.uniform(1.0, 50.0, 2 * N_SAMPLES).astype(np.float32), 200.5 + i))
            wait_for(executor, lambda i=i: len(poses) == i + 1, 10.0, f"pose {i + 1}")
        refused = node.set_parameters([Parameter("world_frame", value="EPSG:32619")])[0]
    assert [p.header.frame_id for p in poses] == ["map", "utm"]
    assert [p.pose.position.x for p in poses] == [330_000.5, 330_001.5]
    assert not refused.successful and "world_frame must be a TF frame name" in refused.reason


def test_a_pose_topic_rclpy_would_refuse_is_refused_at_run_time_and_the_node_goes_on() -> None:
    ns = "/longtopic"
    params = {"slant_resolution": RES, "ground_resolution": RES, "altitude_type": "range",
              "altitude_source": "topic",
              **reliable_inputs(f"{ns}/sss/raw", f"{ns}/altitude")}
    with running(ns, params) as (node, probe, executor):
        result = node.set_parameters([Parameter("pose_topic", value="/" + "p" * 299)])[0]
        probe.send_range(300.0, 5.0)
        executor.spin_once(timeout_sec=0.05)
        probe.ping_pub.publish(ping_image(np.full(2 * N_SAMPLES, 7.0, np.float32), 300.0))
        wait_for(executor, lambda: len(probe.canonical) == 1, 10.0, "a canonical ping")
        assert node.get_parameter("pose_topic").value == ""
    assert not result.successful
    assert "topic length should not exceed '255U - 8U'" in result.reason
    assert "(300 characters)" in result.reason
