"""Play pings into the ``sss_canonical_node`` executable over DDS and record what it publishes.

:func:`run_live_demo` is what ``make demo`` calls: it starts the node in its own process, plays a
survey at a fixed ping rate (each ping stamped with the wall clock when it is sent, its altitude
on ``altitude``), records ``sss/canonical`` and ``sss/waterfall``, writes the last waterfall as a
PNG, stops the node with SIGINT and returns a summary with the end-to-end latency (ping stamp to
canonical ping received). :class:`NodeProcess` and :class:`Player` are reused by
``benchmarks/bench_node.py``.

Altitudes go as ``sensor_msgs/Range`` stamped like their ping (``altitude_type: range``) unless
``params`` names another ``altitude_type``; Float32/Float64 are then sent just before each ping
and stamped by the node on arrival. Set ``ROS_DOMAIN_ID`` and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` first (the Makefile does).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from sss_canonical_ros.errors import SssCanonicalError
from sss_canonical_ros.io.pings import ping_image_fields
from sss_canonical_ros.render.mono8 import write_png

__all__ = ["NodeProcess", "Player", "latency_summary", "ros_arg", "run_live_demo"]


def ros_arg(value: object) -> str:
    """A parameter value as ``-p name:=VALUE`` wants it (floats always read back as floats)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        text = repr(value)
        return text.replace("e", ".0e") if "e" in text and "." not in text else text
    return str(value)


def node_executable() -> str:
    """The installed ``sss_canonical_node`` (beside this Python first, else on PATH)."""
    beside = Path(sys.executable).parent / "sss_canonical_node"
    found = str(beside) if beside.exists() else shutil.which("sss_canonical_node")
    if not found:
        raise SssCanonicalError("sss_canonical_node is not installed (pip install -e .)")
    return found


class NodeProcess:
    """A node executable in its own process; ``stop()`` sends SIGINT and returns the exit code."""

    def __init__(self, command: list[str], namespace: str, params: Mapping[str, object]) -> None:
        args = [*command, "--ros-args", "-r", f"__ns:={namespace}"]
        for name, value in params.items():
            args += ["-p", f"{name}:={ros_arg(value)}"]
        self.proc = subprocess.Popen(
            args, env=os.environ.copy(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            text=True,
        )
        self.output = ""

    def stop(self, timeout: float = 15.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            self.output, _ = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.output, _ = self.proc.communicate()
        return self.proc.returncode


class Player:
    """Publishes pings and altitudes into ``namespace``, records the node's outputs.

    Receives in its own executor thread; ``latencies`` holds one value (s) per canonical ping.
    """

    def __init__(self, namespace: str, altitude_type: str = "range") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import Image, Range
        from std_msgs.msg import Float32, Float64

        self._context = rclpy.Context()
        rclpy.init(context=self._context)
        self.node = rclpy.create_node("sss_player", namespace=namespace, context=self._context)
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self._altitude_type = altitude_type
        altitude_msg = {"range": Range, "float32": Float32, "float64": Float64}[altitude_type]
        self._ping_pub = self.node.create_publisher(Image, "sss/raw", qos)
        self._altitude_pub = self.node.create_publisher(altitude_msg, "altitude", qos)
        self._lock = threading.Lock()
        self.canonical_stamps: list[float] = []
        self.latencies: list[float] = []
        self.canonical_width = 0
        self.last_waterfall = None
        self.waterfalls = 0
        self.node.create_subscription(Image, "sss/canonical", self._on_canonical, qos)
        self.node.create_subscription(Image, "sss/waterfall", self._on_waterfall, qos)
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        try:
            self._executor.spin()
        except ExternalShutdownException:
            pass

    def _on_canonical(self, msg) -> None:
        received = time.time()
        stamp = _seconds(msg.header.stamp)
        with self._lock:
            self.canonical_stamps.append(stamp)
            self.latencies.append(received - stamp)
            self.canonical_width = msg.width

    def _on_waterfall(self, msg) -> None:
        with self._lock:
            self.waterfalls += 1
            self.last_waterfall = msg

    def wait_matched(self, timeout: float = 20.0, node: NodeProcess | None = None) -> None:
        """Until the node's reader and writers are discovered both ways (or ``node`` exits)."""
        deadline = time.monotonic() + timeout
        topic = self.node.resolve_topic_name("sss/canonical")
        while not (self._ping_pub.get_subscription_count() and
                   self._altitude_pub.get_subscription_count() and
                   self.node.count_publishers(topic)):
            if node is not None and node.proc.poll() is not None:
                node.stop()
                raise SssCanonicalError(f"the node exited with {node.proc.returncode}: "
                                        f"{node.output.strip().splitlines()[-1:]}")
            if time.monotonic() > deadline:
                raise SssCanonicalError(f"the node did not appear on DDS within {timeout} s")
            time.sleep(0.02)
        time.sleep(0.5)  # the node's side of the endpoint matching may lag ours a little

    def send(self, row: np.ndarray, altitude: float) -> float:
        """Publish one ping (stamped now) and its altitude; returns the stamp, s."""
        from builtin_interfaces.msg import Time
        from sensor_msgs.msg import Image, Range
        from std_msgs.msg import Header

        now = time.time_ns()
        header = Header(stamp=Time(sec=now // 1_000_000_000, nanosec=now % 1_000_000_000),
                        frame_id="sss")
        if self._altitude_type == "range":
            self._altitude_pub.publish(Range(header=header, range=float(altitude)))
        else:
            message_type: Any = self._altitude_pub.msg_type
            self._altitude_pub.publish(message_type(data=float(altitude)))
        self._ping_pub.publish(Image(header=header, **ping_image_fields(row)))
        return now * 1e-9

    def play(self, rows: np.ndarray, altitudes: np.ndarray, rate_hz: float) -> list[float]:
        """Send every ping at ``rate_hz`` on a fixed schedule; returns their stamps."""
        period = 1.0 / rate_hz
        start = time.monotonic()
        stamps = []
        for i, (row, altitude) in enumerate(zip(rows, altitudes, strict=True)):
            delay = start + i * period - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            stamps.append(self.send(row, altitude))
        return stamps

    def reset(self) -> None:
        """Forget what was received so far (after a warm-up)."""
        with self._lock:
            self.canonical_stamps.clear()
            self.latencies.clear()

    def wait_received(self, count: int, timeout: float) -> None:
        """Until ``count`` canonical pings arrived or ``timeout`` s passed."""
        deadline = time.monotonic() + timeout
        while len(self.canonical_stamps) < count and time.monotonic() < deadline:
            time.sleep(0.02)

    def close(self) -> None:
        import rclpy

        self._executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self._context)
        self._thread.join(timeout=5.0)


def _seconds(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def latency_summary(latencies: list[float]) -> dict[str, float]:
    """p50 / p99 / max of latencies (s) in ms; NaN when there are none."""
    if not latencies:
        return {"latency_p50_ms": float("nan"), "latency_p99_ms": float("nan"),
                "latency_max_ms": float("nan")}
    ms = 1e3 * np.asarray(latencies)
    p50, p99 = np.percentile(ms, [50, 99])
    return {"latency_p50_ms": float(p50), "latency_p99_ms": float(p99),
            "latency_max_ms": float(ms.max())}


def run_live_demo(rows: np.ndarray, altitudes: np.ndarray, rate_hz: float,
                  params: dict, out_dir: Path) -> dict:
    """Play ``rows`` ``(N, 2n)`` with ``altitudes`` ``(N,)`` m through the node at ``rate_hz``.

    Writes ``out_dir/live_waterfall.png`` (the last waterfall the node published) and returns
    ``pings_sent``, ``canonical_received``, ``waterfalls_received``, ``canonical_width``,
    ``latency_p50_ms``/``latency_p99_ms``/``latency_max_ms``, ``exit_code`` and ``png``.
    """
    rows, altitudes = np.asarray(rows), np.asarray(altitudes, dtype=np.float64)
    if rows.ndim != 2 or altitudes.shape != (rows.shape[0],):
        raise SssCanonicalError(
            f"rows must be (N, 2n) and altitudes (N,), got {rows.shape} and {altitudes.shape}"
        )
    if not rate_hz > 0:
        raise SssCanonicalError(f"rate_hz must be > 0, got {rate_hz!r}")
    params = {"altitude_type": "range", **params}
    namespace = "/demo"
    node = NodeProcess([node_executable()], namespace, params)
    player, stamps = None, []
    try:
        player = Player(namespace, str(params["altitude_type"]))
        player.wait_matched(node=node)
        stamps = player.play(rows, altitudes, rate_hz)
        player.wait_received(len(stamps), timeout=5.0)
        # The waterfall of the last ping comes within one waterfall period.
        deadline = time.monotonic() + 2.0 / float(params.get("waterfall_rate", 2.0)) + 1.0
        while time.monotonic() < deadline:
            last = player.last_waterfall
            if last is not None and abs(_seconds(last.header.stamp) - stamps[-1]) < 1e-6:
                break
            time.sleep(0.02)
    finally:
        exit_code = node.stop()
        if player is not None:
            player.close()
    png = None
    if player.last_waterfall is not None:
        msg = player.last_waterfall
        picture = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.width)
        png = str(write_png(Path(out_dir) / "live_waterfall.png", picture, overwrite=True))
    return {
        "pings_sent": len(stamps),
        "canonical_received": len(player.canonical_stamps),
        "waterfalls_received": player.waterfalls,
        "canonical_width": player.canonical_width,
        **latency_summary(player.latencies),
        "exit_code": exit_code,
        "png": png,
    }
