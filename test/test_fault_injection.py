"""Fault injection: a seeded corpus of mutants of four inputs (the first 80 packets of the real
XTF in test/data/xtf, an MCAP rosbag2 folder, a sqlite3 rosbag2 folder, a bare .mcap) —
truncations, flipped and zeroed bytes, huge sizes, wrong message types, broken metadata.yaml —
each replayed as a real process (test/fault_runner.py) with a timeout. For every mutant: no
hang, no traceback, an exit code of the documented table (0, or 1 with exactly one line on
stderr), every output that exists opens and holds as many canonical messages as the summary
says (the NPZ as many rows), and the input is byte for byte unchanged."""

from __future__ import annotations

import hashlib
import re
import shutil
import struct
import time
from pathlib import Path

import numpy as np
import pytest
from bagfactory import STORE, image_msg, make_synthetic, survey_messages, write_bag
from fault_runner import run_in_subprocess

from sss_canonical_ros.commands.exits import EXIT_BAD_INPUT, EXIT_OK
from sss_canonical_ros.io.bags import open_bag

pytestmark = pytest.mark.slow

SEED = 20261215
XTF_PACKETS = 80  # of the real file: a valid XTF of its own, quick to replay
IMAGE, RANGE = b"sensor_msgs/msg/Image", b"sensor_msgs/msg/Range"  # the same length


def _digest(path: Path) -> str:
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def _bases(tmp: Path, xtf_path: Path) -> dict[str, Path]:
    data = xtf_path.read_bytes()
    end = 1024
    for _ in range(XTF_PACKETS):
        end += struct.unpack_from("<I", data, end + 10)[0]
    (tmp / "base.xtf").write_bytes(data[:end])
    s = make_synthetic(n_pings=150, n=300, seed=5)
    rows = (s.values * 60000).astype(np.uint16)
    msgs = survey_messages(s, [image_msg(r, t, "mono16", False)
                               for r, t in zip(rows, s.ping_stamps, strict=True)],
                           "sensor_msgs/msg/Image")
    write_bag(tmp / "mcap_bag", msgs)
    write_bag(tmp / "sqlite_bag", msgs, storage="sqlite3")
    from rosbags.rosbag2 import StoragePlugin, Writer

    with Writer(tmp / "plain", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns: dict = {}
        for topic, msgtype, t, msg in msgs:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=STORE)
            w.write(conns[topic], t, STORE.serialize_cdr(msg, msgtype))
    shutil.copy(next((tmp / "plain").glob("*.mcap")), tmp / "bare.mcap")
    return {"xtf": tmp / "base.xtf", "mcap": tmp / "mcap_bag", "sqlite3": tmp / "sqlite_bag",
            "bare": tmp / "bare.mcap"}


def _storage(path: Path) -> Path:
    if path.is_file():
        return path
    return next(p for p in path.iterdir() if p.suffix in (".mcap", ".db3"))


def _mutants(tmp: Path, bases: dict[str, Path]) -> list[tuple[str, Path]]:
    """``(name, path)`` of every mutant, each a fresh copy of its base, changed."""
    rng = np.random.default_rng(SEED)
    out: list[tuple[str, Path]] = []

    def mutant(kind: str, base: Path, name: str, change) -> None:
        dest = tmp / "mutants" / f"{kind}-{name}{base.suffix}"
        dest.parent.mkdir(exist_ok=True)
        (shutil.copytree if base.is_dir() else shutil.copy)(base, dest)
        target = _storage(dest)
        data = bytearray(target.read_bytes())
        change(data, dest)
        target.write_bytes(bytes(data))
        out.append((f"{kind}-{name}", dest))

    for kind, base in bases.items():
        size = _storage(base).stat().st_size
        for i, frac in enumerate(rng.uniform(0.02, 0.995, 3)):
            mutant(kind, base, f"truncate{i}", lambda d, _, n=int(size * frac): d.__delitem__(
                slice(n, None)))
        for i in range(2):
            at = rng.integers(0, size, 24)
            mutant(kind, base, f"flip{i}", lambda d, _, at=at: [
                d.__setitem__(int(a), d[int(a)] ^ 0xFF) for a in at])
        for i in range(2):
            a = int(rng.integers(0, size - 8))
            mutant(kind, base, f"zero{i}", lambda d, _, a=a: d.__setitem__(slice(a, a + 8),
                                                                           bytes(8)))
        a = int(rng.integers(0, size - 8)) & ~7
        mutant(kind, base, "huge", lambda d, _, a=a: d.__setitem__(slice(a, a + 8),
                                                                   b"\xff" * 8))
        mutant(kind, base, "type", lambda d, _: d.__setitem__(
            slice(None), d.replace(IMAGE, RANGE)))
        if kind == "xtf":
            # A packet declaring 2^31 - 1 bytes, and a file header of another format.
            k = int(rng.integers(3, XTF_PACKETS - 3))

            def huge_record(d, _, k=k):
                at = 1024
                for _ in range(k):
                    at += struct.unpack_from("<I", d, at + 10)[0]
                struct.pack_into("<I", d, at + 10, 2**31 - 1)
            mutant(kind, base, "num-bytes", huge_record)
            mutant(kind, base, "file-format", lambda d, _: d.__setitem__(0, 0x7A))
        elif kind != "bare":
            def metadata(change):
                def apply(d, dest):
                    m = dest / "metadata.yaml"
                    m.write_text(change(m.read_text()))
                return apply
            mutant(kind, base, "meta-count", metadata(lambda t: re.sub(
                r"message_count: \d+", "message_count: 999999999", t)))
            mutant(kind, base, "meta-cut", metadata(lambda t: t[: len(t) // 2]))
            mutant(kind, base, "meta-type", metadata(lambda t: t.replace(
                "sensor_msgs/msg/Image", "sensor_msgs/msg/Range")))
            mutant(kind, base, "meta-garbage", metadata(lambda t: "\x00\xff{[: not yaml"))
    return out


def _summary_count(stdout: str) -> int | None:
    m = re.search(r"/sss/canonical (\d+) messages", stdout)
    return int(m.group(1)) if m else None


def test_mutated_inputs_give_documented_exits_and_valid_outputs(tmp_path, xtf_path):
    bases = _bases(tmp_path, xtf_path)
    mutants = _mutants(tmp_path, bases)
    assert len(mutants) >= 40
    before = {name: _digest(path) for name, path in mutants}
    jobs = []
    for i, (name, path) in enumerate(mutants):
        extra = ["--waterfall"] if i % 3 == 0 else (["-j", "2"] if i % 7 == 1 else [])
        jobs.append({"argv": ["replay", str(path), "-o", str(tmp_path / "out" / name),
                              "--npz", str(tmp_path / "out" / f"{name}.npz"), *extra],
                     "timeout": 30.0})
    (tmp_path / "out").mkdir()
    results = run_in_subprocess(jobs, str(tmp_path), timeout=240.0)
    failures = []
    codes: dict[int | None, int] = {}
    for (name, path), r in zip(mutants, results, strict=True):
        codes[r["exit"]] = codes.get(r["exit"], 0) + 1
        err = r["stderr"].strip().splitlines()
        out, npz = tmp_path / "out" / name, tmp_path / "out" / f"{name}.npz"
        problems = []
        if r["hung"]:
            problems.append("hung")
        if r["exit"] not in (EXIT_OK, EXIT_BAD_INPUT):
            problems.append(f"exit {r['exit']}")
        if "Traceback" in r["stderr"] or len(err) != (0 if r["exit"] == EXIT_OK else 1):
            problems.append(f"stderr {err[-3:]}")
        told = _summary_count(r["stdout"])
        if out.exists():
            try:
                with open_bag(out) as b:
                    info = b.topics.get("/sss/canonical")
                    count = info.count if info else 0
                if told is not None and count != told:
                    problems.append(f"bag holds {count}, summary says {told}")
            except Exception as e:  # noqa: BLE001 - any failure to open is the finding
                problems.append(f"output does not open: {e}")
        if npz.exists():
            try:
                rows = np.load(npz)["canonical"].shape[0]
                if told is not None and rows != told:
                    problems.append(f"npz holds {rows} rows, summary says {told}")
            except Exception as e:  # noqa: BLE001
                problems.append(f"npz does not open: {e}")
        if _digest(path) != before[name]:
            problems.append("input changed")
        if problems:
            failures.append(f"{name}: {'; '.join(problems)}")
    assert not failures, "\n".join(failures)
    # The corpus exercises both outcomes: some mutants still replay, most are refused.
    assert codes.get(EXIT_OK, 0) > 0 and codes.get(EXIT_BAD_INPUT, 0) > 0, codes


# -- the live node: every parameter it accepts is one it can apply -------------------------


def _run_time_values(spec) -> list[object]:
    """Values of one parameter a running node is asked to take: the ends of its range, every
    choice, both booleans, and for a free string names rclpy takes and names it would not."""
    if spec.choices:
        return list(spec.choices)
    if spec.type is bool:
        return [not spec.default, spec.default]
    if spec.low is not None and spec.high is not None:
        return [spec.type(spec.low), spec.type(spec.high)]
    if spec.name == "pose_topic":
        return ["odom", "/nav/odom", "~/odom", "~odom", "/" + "p" * 299, "odom pose", ""]
    if spec.name == "world_frame":
        return ["utm", "auv/odom", "EPSG:32619", "/map", ""]
    raise AssertionError(f"no fault values for {spec.name}: add them here")


@pytest.mark.ros
def test_every_parameter_value_a_running_node_accepts_it_can_apply() -> None:
    """Each value of every parameter set while 2 x 1024-sample pings stream (2 x 1024 bins: a
    grid the waterfall's memory budget shrinks at 20000 rows): accepted or refused with a
    reason, never a crash; the node publishes after each. As found: waterfall_height 20000 and
    a 300-character pose_topic were accepted and killed the node at the next ping."""
    from node_harness import ping_image, reliable_inputs, running
    from rclpy.parameter import Parameter

    from sss_canonical_ros.core.parameters import PARAMETERS

    ns = "/faults"
    params = {"altitude_type": "range", "altitude_source": "topic", "slant_resolution": 0.05,
              **reliable_inputs(f"{ns}/sss/raw", f"{ns}/altitude")}
    rng = np.random.default_rng(SEED)
    refused: dict[str, str] = {}
    stamp = [1000.0]

    def ping(node, probe, executor) -> None:
        stamp[0] += 0.1
        probe.send_range(stamp[0], 6.0)
        executor.spin_once(timeout_sec=0.01)
        probe.ping_pub.publish(ping_image(rng.uniform(1, 99, 2 * 1024).astype(np.float32),
                                          stamp[0]))

    with running(ns, params) as (node, probe, executor):
        for spec in PARAMETERS:
            original = node.get_parameter(spec.name).value
            for value in _run_time_values(spec):
                result = node.set_parameters([Parameter(spec.name, value=value)])[0]
                if not result.successful:
                    assert result.reason, (spec.name, value)
                    refused[f"{spec.name}={str(value)[:12]}"] = result.reason
                ping(node, probe, executor)  # the change is applied with this ping
                executor.spin_once(timeout_sec=0.05)  # a crash in the ping raises here
                if result.successful and spec.name == "sonar_calibration":
                    # As found: accepted and never applied (the pipeline kept its own copy).
                    assert node._pipeline.calibrate is value
                # Back to the original: pings must come out again. (After a new altitude
                # subscription the node may hold a ping's altitude from the sample before:
                # several tries.)
                assert node.set_parameters([Parameter(spec.name, value=original)])[0].successful
                before = len(probe.canonical)
                deadline = time.monotonic() + 10.0
                while len(probe.canonical) == before:
                    assert time.monotonic() < deadline, f"no ping out after {spec.name}={value}"
                    ping(node, probe, executor)
                    for _ in range(5):
                        executor.spin_once(timeout_sec=0.01)
    # What was refused, and only that: names rclpy or tf2 would not take.
    assert set(refused) == {"pose_topic=~odom", "pose_topic=/ppppppppppp",
                            "pose_topic=odom pose", "world_frame=EPSG:32619", "world_frame=/map",
                            "world_frame="}, refused


def _refused_start_values(spec) -> list[str]:
    """``-p`` values (as typed) a node must refuse at start, one line, never a traceback."""
    if spec.choices:
        return ["bogus"]
    if spec.type is bool:
        return ["maybe"]
    if spec.type is int:
        return [str(int(spec.high) + 1), "2.5"]
    if spec.low is not None and spec.high is not None:
        return [repr(float(spec.high) * 2 + 1.0)]
    return {"pose_topic": ["/" + "p" * 299, "~odom"], "world_frame": ["EPSG:32619"]}[spec.name]


def test_every_parameter_value_a_node_cannot_apply_is_refused_at_start(tmp_path) -> None:
    """The node's own entry point with each refused start value: exit 1 and "refusing to
    start: <the reason>" (as found: a 300-character pose_topic gave a traceback)."""
    from sss_canonical_ros.core.parameters import PARAMETERS

    cases = [(spec.name, value) for spec in PARAMETERS for value in _refused_start_values(spec)]
    jobs = [{"node": True, "argv": ["--ros-args", "-r", f"__ns:=/start{i}", "-p",
                                    f"{name}:={value}"], "timeout": 30.0}
            for i, (name, value) in enumerate(cases)]
    results = run_in_subprocess(jobs, str(tmp_path), timeout=300.0)
    failures = []
    for (name, value), r in zip(cases, results, strict=True):
        log = r["stdout"] + r["stderr"]
        said = [line for line in log.splitlines() if "refusing to start:" in line]
        if r["hung"] or r["exit"] != 1 or "Traceback" in log or len(said) != 1 or \
                name not in said[0]:
            failures.append(f"{name}={value[:20]}: exit {r['exit']}, hung {r['hung']}, "
                            f"{log.strip().splitlines()[-3:]}")
    assert not failures, "\n".join(failures)
