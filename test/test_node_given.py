"""What the node is given at start, as a user gives it: the installed executable in a process.

A typo (``-p lamberian_law:=cos``, a misspelt key in the ``--params-file``, a QoS override for
a topic that does not exist) is warned of, naming the parameter it is closest to, and the node
logs the configuration it really runs with. A start value rclpy itself would refuse later (a
``pose_topic`` of 300 characters, beyond DDS's 247) is refused at start with its reason: exit 1,
"refusing to start", no traceback.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

pytestmark = [pytest.mark.ros, pytest.mark.slow]

NODE = Path(sys.executable).parent / "sss_canonical_node"


def _node(*ros_args: str) -> list[str]:
    if not NODE.exists():
        pytest.skip(f"{NODE} is not installed (pip install -e .)")
    return [str(NODE), "--ros-args", *ros_args]


def _run_until(cmd: list[str], line: str, timeout: float = 30.0) -> str:
    """Start ``cmd``, read its log until a line holding ``line``, stop it with SIGINT; the log.
    """
    proc = subprocess.Popen(cmd, env=os.environ.copy(), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    seen: list[str] = []
    deadline = time.monotonic() + timeout
    try:
        assert proc.stdout is not None
        for text in proc.stdout:
            seen.append(text)
            if line in text or time.monotonic() > deadline:
                break
        proc.send_signal(signal.SIGINT)
        rest, _ = proc.communicate(timeout=15)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    log = "".join(seen) + (rest or "")
    assert proc.returncode == 0, log
    return log


def test_typos_are_warned_with_the_closest_parameter_and_the_configuration_logged(
        tmp_path) -> None:
    params = tmp_path / "typo.yaml"
    params.write_text("/**:\n  ros__parameters:\n    altitude_sourc: topic\n"
                      "    ground_resolution: 0.1\n")
    log = _run_until(_node(
        "-r", "__ns:=/typos", "-p", "lamberian_law:=cos", "--params-file", str(params),
        "-p", "qos_overrides./typos/sss/raww.subscription.depth:=5"), "configuration:")
    assert ("parameter 'lamberian_law' is not a parameter of sss_canonical (did you mean "
            "'lambertian_law'?): ignored") in log
    assert ("parameter 'altitude_sourc' is not a parameter of sss_canonical (did you mean "
            "'altitude_source'?): ignored") in log
    assert ("parameter 'qos_overrides./typos/sss/raww.subscription.depth' is not a parameter "
            "of sss_canonical (did you mean 'qos_overrides./typos/sss/raw.subscription.depth'"
            "?): ignored") in log
    # The configuration in use: the default law and altitude source (the typos applied
    # nothing), the file's ground resolution.
    assert "configuration: law adaptive (learnt over 50 pings)" in log
    assert "altitude from the altitude topic (float32, held up to 1 s), else the sonar's" in log
    assert "grid 0.1 m bins out to the first ping's slant range" in log
    # Declared names are not warned of: rclpy's use_sim_time, a real QoS override.
    assert log.count("is not a parameter of") == 3


def test_correct_overrides_give_no_warning() -> None:
    log = _run_until(_node("-r", "__ns:=/notypos", "-p", "lambertian_law:=cos",
                           "-p", "use_sim_time:=true",
                           "-p", "qos_overrides./notypos/sss/raw.subscription.depth:=5"),
                     "configuration:")
    assert "is not a parameter of" not in log
    assert "configuration: law cos, beam pattern" in log


NS200 = "/" + "n" * 199


@pytest.mark.parametrize(("namespace", "value", "why"), [
    ("/badpose", "/" + "a" * 300, "topic length should not exceed '255U - 8U'"),
    # 60 characters are a name, but not in a namespace of 200: it is checked expanded.
    (NS200, "o" * 60, "topic length should not exceed '255U - 8U'"),
])  # every other refused start value: test_fault_injection.py (the node's entry point)
def test_a_pose_topic_rclpy_would_refuse_is_refused_at_start(namespace: str, value: str,
                                                             why: str) -> None:
    proc = subprocess.run(_node("-r", f"__ns:={namespace}", "-p", f"pose_topic:={value}"),
                          env=os.environ.copy(), capture_output=True, text=True, timeout=30)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 1, log
    assert "refusing to start: pose_topic" in log and why in log
    assert "Traceback" not in log
