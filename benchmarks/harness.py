"""What every benchmark shares: DDS kept on loopback, and a median timer."""

from __future__ import annotations

import os
import random
import statistics
import time
from collections.abc import Callable

__all__ = ["keep_dds_on_loopback", "median_time"]


def keep_dds_on_loopback() -> None:
    """Discovery on loopback only and a random domain, unless the caller set them already.

    Without ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` Fast DDS multicasts discovery out of
    every interface; call this before rclpy starts.
    """
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(1, 100)))


def median_time(fn: Callable[[], object], repeats: int) -> float:
    """Median wall time of ``repeats`` calls of ``fn``, s."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)
