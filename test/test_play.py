"""``sss-canonical play``: a recorded bag onto its topics at its pace, into the real node, over
real DDS (ros/player.py, io/playback.py, commands/play.py).

Rehearsing live means: the node gets every ping with its recorded header, and with ``--clock``
and ``use_sim_time`` it stamps headerless altitudes in the recording's time, so that they meet
the pings (without the clock they never do: every ping is skipped ``no_altitude``).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from bagfactory import T0_NS, image_msg, write_bag
from hypothesis import given
from hypothesis import strategies as st

from sss_canonical_ros.io.playback import Pace

N_PINGS = 30
N_SAMPLES = 120
ALTITUDE = 5.0
BAG_START_NS = T0_NS - 500_000_000


def _bag(path: Path, n_pings: int = N_PINGS) -> tuple[np.ndarray, np.ndarray]:
    """Pings at 10 Hz (mono16) with a headerless Float32 altitude 20 ms before each and one
    0.5 s before the first (DDS keeps no order between two topics: the first ping must not
    depend on 20 ms), and a topic the node does not read; returns the rows and the ping
    stamps (ns). The bag starts with that first altitude, at BAG_START_NS."""
    rng = np.random.default_rng(4)
    rows = rng.integers(1000, 60000, (n_pings, 2 * N_SAMPLES)).astype(np.uint16)
    stamps = T0_NS + np.arange(n_pings, dtype=np.int64) * 100_000_000
    from bagfactory import STORE

    messages = [("/altitude", "std_msgs/msg/Float32", BAG_START_NS,
                 STORE.types["std_msgs/msg/Float32"](data=ALTITUDE))]
    for row, t in zip(rows, stamps, strict=True):
        messages.append(("/altitude", "std_msgs/msg/Float32", int(t) - 20_000_000,
                         STORE.types["std_msgs/msg/Float32"](data=ALTITUDE)))
        messages.append(("/sss/raw", "sensor_msgs/msg/Image", int(t),
                         image_msg(row, int(t), "mono16", False)))
    messages.append(("/depth", "std_msgs/msg/Float64", int(stamps[-1]),
                     STORE.types["std_msgs/msg/Float64"](data=12.0)))
    write_bag(path, sorted(messages, key=lambda m: m[2]))
    return rows, stamps


@given(start=st.integers(0, 2**62), rate=st.floats(0.01, 1000.0),
       wall=st.floats(0.0, 1e6), later=st.floats(0.0, 1e4))
def test_the_pace_maps_bag_time_to_wall_time_at_rate(start, rate, wall, later) -> None:
    pace = Pace(start, rate, wall)
    assert pace.due(start) == wall
    # dt of bag time is dt / rate of wall time, both ways.
    t = start + int(later * 1e9)
    assert pace.due(t) == pytest.approx(wall + later / rate, rel=1e-9, abs=1e-6)
    w = wall + later
    assert pace.bag_time_ns(w) == pytest.approx(start + later * rate * 1e9, rel=1e-9, abs=2e3)
    assert pace.bag_time_ns(pace.due(t)) == pytest.approx(t, rel=1e-12, abs=5e3)


@contextmanager
def _listening(topics: dict[str, tuple[type, object]]):
    """A listener node in an rclpy context of its own, recording each topic (``{topic:
    (message type, QoS)}``): yields its executor and ``{topic: [messages]}``."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    context = rclpy.Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    listener = Node("listener", context=context)
    got: dict[str, list] = {t: [] for t in topics}
    for topic, (msg_type, qos) in topics.items():
        listener.create_subscription(msg_type, topic, got[topic].append, qos)
    executor.add_node(listener)
    try:
        yield executor, got
    finally:
        executor.shutdown()
        listener.destroy_node()
        rclpy.try_shutdown(context=context)


def _play_in_thread(*args, **kwargs):
    from sss_canonical_ros.ros.player import play

    out: dict = {}

    def target() -> None:
        try:
            out["summary"] = play(*args, **kwargs)
        except BaseException as e:  # shown by the test
            out["error"] = e

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    return thread, out


@pytest.mark.ros
@pytest.mark.parametrize("clock", [True, False])
def test_a_bag_played_into_the_node_with_and_without_its_clock(tmp_path, clock) -> None:
    from node_harness import image_array, latest_diagnostics, reliable_inputs, running, stamp_of
    from node_harness import wait_for as wait

    from sss_canonical_ros.core import CanonicalConfig, canonicalize
    from sss_canonical_ros.ros.player import PlayOptions

    rows, stamps = _bag(tmp_path / "bag")
    ns = "/played" if clock else "/unclocked"
    params = {"use_sim_time": clock, "altitude_type": "float32", "altitude_source": "topic",
              "lambertian_law": "cos2", "slant_resolution": 0.05, "ground_resolution": 0.1,
              **reliable_inputs(f"{ns}/sss/raw", f"{ns}/altitude")}
    options = PlayOptions(rate=4.0, clock_hz=40.0 if clock else 0.0, delay=0.3,
                          wait_for_subscribers=10.0,
                          remap={"/sss/raw": f"{ns}/sss/raw", "/altitude": f"{ns}/altitude"},
                          topics=("/sss/raw", "/altitude"))
    with running(ns, params) as (node, probe, executor):
        thread, out = _play_in_thread(tmp_path / "bag", options)
        wait(executor, lambda: not thread.is_alive(), 30.0, "the play to end")
        assert "error" not in out, out
        if clock:
            # Every ping published. (No diagnostics check here: on the bag's clock the node's
            # 1 s timer stops with the clock when the play ends, as with ros2 bag play.)
            wait(executor, lambda: len(probe.canonical) == N_PINGS, 10.0, "every ping")
        else:
            report = latest_diagnostics(executor, probe, lambda d: d["pings_in"] == "30")
    summary = out["summary"]
    assert summary.published == {f"{ns}/sss/raw": N_PINGS, f"{ns}/altitude": N_PINGS + 1}
    assert "/depth" not in summary.published and summary.passes == 1
    # It cannot play faster than the recording at --rate 4 (3.4 s: 0.85 s and the delay).
    assert summary.seconds >= (stamps[-1] - BAG_START_NS) * 1e-9 / 4.0 + 0.3
    if not clock:
        # The recording's stamps and the wall clock never meet: no ping gets an altitude.
        assert report["skipped_no_altitude"] == "30" and not probe.canonical
        assert summary.clock_messages == 0
        return
    assert summary.clock_messages >= 20  # 40 Hz over at least 0.7 s and the delay
    got = {round(stamp_of(m) * 1e9): image_array(m)[0] for m in probe.canonical}
    assert sorted(got) == [int(t) for t in stamps]  # the recorded headers, every one
    cfg = CanonicalConfig(slant_resolution=0.05, ground_resolution=0.1, lambertian_law="cos2")
    for row, t in zip(rows, stamps, strict=True):
        np.testing.assert_array_equal(got[int(t)], canonicalize(row, ALTITUDE, cfg))


@pytest.mark.ros
def test_topics_start_offset_and_remap(tmp_path) -> None:
    from node_harness import RELIABLE, stamp_of
    from node_harness import wait_for as wait
    from sensor_msgs.msg import Image
    from std_msgs.msg import Float32

    from sss_canonical_ros.ros.player import PlayOptions

    _, stamps = _bag(tmp_path / "bag")
    with _listening({"/sonar/raw": (Image, RELIABLE), "/altitude": (Float32, RELIABLE)}) as (
            executor, got):
        options = PlayOptions(rate=10.0, topics=("/sss/raw",), start_offset=1.5,
                              remap={"/sss/raw": "/sonar/raw"}, wait_for_subscribers=10.0)
        thread, out = _play_in_thread(tmp_path / "bag", options)
        wait(executor, lambda: not thread.is_alive(), 30.0, "the play to end")
        executor.spin_once(timeout_sec=0.2)
        wait(executor, lambda: len(got["/sonar/raw"]) == 20, 5.0, "20 pings")
    assert "error" not in out, out
    # The bag starts with the first altitude, 0.5 s before the first ping: 1.5 s in, ping 10.
    assert [round(stamp_of(m) * 1e9) for m in got["/sonar/raw"]] == [int(t) for t in stamps[10:]]
    assert not got["/altitude"] and out["summary"].published == {"/sonar/raw": 20}


@pytest.mark.ros
def test_an_xtf_plays_through_the_importers_conversion(xtf_path, capsys) -> None:
    from node_harness import wait_for as wait
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Image, Range

    from sss_canonical_ros.commands.main import main

    result: dict = {}
    argv = ["play", str(xtf_path), "--rate", "100", "--topics", "/sss/raw", "/altitude",
            "--wait-for-subscribers", "10"]
    # 52 s of survey in 0.5 s: the listener's history holds every message until it is spun
    # (DDS acknowledges on receipt; a loaded test thread takes them later).
    deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    with _listening({"/sss/raw": (Image, deep), "/altitude": (Range, deep)}) as (
            executor, got):
        thread = threading.Thread(target=lambda: result.update(code=main(argv)), daemon=True)
        thread.start()
        wait(executor, lambda: not thread.is_alive(), 60.0, "the play to end")
        # Every ping, and the altitude of each but the one without a recorded altitude.
        wait(executor, lambda: len(got["/sss/raw"]) == 461 and len(got["/altitude"]) == 460,
             20.0, "461 pings and 460 altitudes")
    pings = got["/sss/raw"]
    assert all(r.range > 0 for r in got["/altitude"])  # SensorPrimaryAltitude, as imported
    out = capsys.readouterr().out
    assert result["code"] == 0
    assert pings[0].encoding == "mono16" and pings[0].header.frame_id
    assert "the node needs: --ros-args -p slant_resolution:=" in out
    assert "-p altitude_type:=range" in out
    assert "played  921 messages: /sss/raw 461, /altitude 460" in out


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_looping_play_ends_cleanly_on_a_stop_signal(tmp_path, signum) -> None:
    from node_harness import RELIABLE
    from node_harness import wait_for as wait
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Image

    _bag(tmp_path / "bag", n_pings=10)  # 1.4 s of recording, played at rate 4: 0.35 s a pass
    exe = Path(sys.executable).parent / "sss-canonical"
    if not exe.exists():
        pytest.skip(f"{exe} is not installed (pip install -e .)")
    clock_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    with _listening({"/sss/raw": (Image, RELIABLE), "/clock": (Clock, clock_qos)}) as (
            executor, got):
        proc = subprocess.Popen([str(exe), "play", str(tmp_path / "bag"), "--loop", "--clock",
                                 "--rate", "4", "--topics", "/sss/raw",
                                 "--wait-for-subscribers", "10"],
                                env=os.environ.copy(), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        try:
            wait(executor, lambda: len(got["/sss/raw"]) > 25, 30.0, "a third pass")
            proc.send_signal(signum)
            out, err = proc.communicate(timeout=15)
            time.sleep(0.2)
            executor.spin_once(timeout_sec=0.1)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
    clocks = got["/clock"]
    assert proc.returncode == 128 + signum, err
    assert err.strip().splitlines()[-1] == (
        f"sss-canonical play: interrupted by {signal.Signals(signum).name}")
    assert "Traceback" not in err
    assert ", stopped" in out and "/sss/raw" in out
    # Every pass starts the bag's clock again at its first log time (as ros2 bag play --loop).
    seconds = [c.clock.sec + 1e-9 * c.clock.nanosec for c in clocks]
    starts = [s for s in seconds if abs(s - BAG_START_NS * 1e-9) < 1e-6]
    assert len(starts) >= 2 and min(seconds) == pytest.approx(BAG_START_NS * 1e-9)


@pytest.mark.ros
def test_a_bag_holding_less_than_it_declares_plays_what_it_holds_then_one_line_and_exit_1(
        tmp_path, capsys) -> None:
    import re

    from sss_canonical_ros.commands.main import main

    _bag(tmp_path / "bag")
    meta = tmp_path / "bag" / "metadata.yaml"
    meta.write_text(re.sub(r"message_count: 30\b", "message_count: 40", meta.read_text()))
    assert main(["play", str(tmp_path / "bag"), "--rate", "1000"]) == 1
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "is incomplete" in lines[0] and "(10 lost)" in lines[0], lines
    assert "played  62 messages" in out  # every message it holds, then the one line
    # A copy cut short, one chunk torn: nothing can be read, one line too.
    mcap = next((tmp_path / "bag").glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size * 2 // 3])
    assert main(["play", str(tmp_path / "bag"), "--rate", "1000"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "truncated or corrupt" in err[0], err
    assert main(["play", str(tmp_path / "nothing"), "--rate", "1000"]) == 1
    assert "does not exist" in capsys.readouterr().err
    assert main(["play", str(tmp_path / "bag"), "--rate", "0"]) == 1
    assert "--rate must be a positive number, got 0" in capsys.readouterr().err
