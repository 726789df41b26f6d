"""The cost of ``sss/canonical/cloud`` per ping, against what the node does for a ping without it.

For each ping size (2 x n samples, 0.03 m slant, 0.05 m ground: the node's defaults) it times,
in one process with a subscriber in a second rclpy context (so every message is serialized and
sent over DDS as in the node):

- **ping**: what the node spends per ping without the cloud, with its default parameters
  (``PingPipeline.decide``: the altitude from the topic, the sonar's estimator run as
  ``topic_then_sonar`` does; the adaptive law's transform) plus the canonical Image built and
  published; **cos2 ping** the same with the paper's fixed law and the topic's altitude only;
- **cloud**: ``io.cloud.cloud_fields`` plus the PointCloud2 built and published (the node's
  ``_publish_cloud``).

It prints medians (ms) and cloud / ping; it asserts nothing.

    .venv/bin/python benchmarks/bench_cloud.py [--repeats 200]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np
from harness import keep_dds_on_loopback, median_time

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _row(n: int, repeats: int, rng: np.random.Generator, image_pub, cloud_pub,
         header) -> str:
    """One line of the table: 2 x ``n`` samples per ping."""
    from sensor_msgs.msg import Image, PointCloud2, PointField

    from sss_canonical_ros.core.altitude import OK, AltitudeLookup
    from sss_canonical_ros.core.pipeline import PingPipeline
    from sss_canonical_ros.io.cloud import POINT_FIELDS, cloud_fields, port_positive_offsets
    from sss_canonical_ros.io.pings import canonical_image_fields

    lookup = AltitudeLookup(8.0, OK, 0.0)
    point_fields = [PointField(name=a, offset=o, datatype=t, count=c)
                    for a, o, t, c in POINT_FIELDS]
    grid_params = {"slant_resolution": 0.03, "ground_resolution": 0.05}
    default = PingPipeline(grid_params, fixed_slant_resolution=True)
    cos2 = PingPipeline({**grid_params, "lambertian_law": "cos2", "altitude_source": "topic"},
                        fixed_slant_resolution=True)
    raw = rng.uniform(100, 4000, (1, 2 * n)).astype(np.float32)
    row = cos2.canonicalize(raw, np.array([8.0]), 0.03)[0]
    assert cos2.grid is not None
    offsets = port_positive_offsets(cos2.grid)

    def through(pipeline: PingPipeline):
        def ping() -> None:
            decision = pipeline.decide(raw[0], lookup)
            out = pipeline.canonicalize(raw, np.array([decision.altitude]),
                                        decision.slant_resolution)[0]
            image_pub.publish(Image(header=header, **canonical_image_fields(out)))
        return ping

    def cloud() -> None:
        cloud_pub.publish(PointCloud2(header=header, fields=point_fields,
                                      **cloud_fields(row, offsets, 8.0)))

    ping, ping_cos2 = through(default), through(cos2)
    for fn in (ping, ping_cos2, cloud):  # warm-up (the adaptive law's window fills)
        for _ in range(60):
            fn()
    t_ping = median_time(ping, repeats)
    t_cos2 = median_time(ping_cos2, repeats)
    t_cloud = median_time(cloud, repeats)
    finite = int(np.isfinite(row).sum())
    return (f"| {n} | {row.size} ({finite}) | {1e3 * t_ping:.3f} | {1e3 * t_cos2:.3f} | "
            f"{1e3 * t_cloud:.3f} | {t_cloud / t_ping:.2f} | {t_cloud / t_cos2:.2f} |")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1024, 4096, 8192])
    args = parser.parse_args()
    keep_dds_on_loopback()

    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import Image, PointCloud2
    from std_msgs.msg import Header

    from sss_canonical_ros.ros.node import OUTPUT_QOS

    ours, theirs = rclpy.Context(), rclpy.Context()
    rclpy.init(context=ours)
    rclpy.init(context=theirs)
    node = Node("bench_cloud", context=ours)
    listener = Node("listener", context=theirs)
    image_pub = node.create_publisher(Image, "sss/canonical", OUTPUT_QOS)
    cloud_pub = node.create_publisher(PointCloud2, "sss/canonical/cloud", OUTPUT_QOS)
    listener.create_subscription(Image, "sss/canonical", lambda m: None, OUTPUT_QOS)
    listener.create_subscription(PointCloud2, "sss/canonical/cloud", lambda m: None, OUTPUT_QOS)
    rng = np.random.default_rng(0)
    header = Header(frame_id="sonar")
    print(f"bench_cloud: {args.repeats} repeats, load {os.getloadavg()[0]:.2f} on "
          f"{os.cpu_count()} cores")
    print("| samples/side | bins (finite) | ping ms | cos2 ping ms | cloud ms | cloud / ping "
          "| cloud / cos2 ping |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for n in args.sizes:
        print(_row(n, args.repeats, rng, image_pub, cloud_pub, header))
    print(f"load after {os.getloadavg()[0]:.2f}")
    node.destroy_node()
    listener.destroy_node()
    rclpy.try_shutdown(context=ours)
    rclpy.try_shutdown(context=theirs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
