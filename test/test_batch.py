"""`sss-canonical batch` on Dask: simulated bags plus a truncated real XTF, on an embedded
LocalCluster and on a real `dask scheduler` with two `dask worker` processes on loopback.
Every output equals the single replay of its input; the manifest says what happened; a
rerun skips what is done and redoes what is not; Ctrl-C leaves a valid manifest."""

from __future__ import annotations

import json
import os
import pickle
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from bagfactory import read_canonical

from sss_canonical_ros.batch import BAG, DONE, MANIFEST, NPZ
from sss_canonical_ros.batch.inputs import InputTask
from sss_canonical_ros.batch.tasks import PARTIAL_MARK, run_input
from sss_canonical_ros.commands.main import main
from sss_canonical_ros.io.bags import INCOMPLETE_MARKER
from sss_canonical_ros.io.parameter_file import load_parameter_file
from sss_canonical_ros.io.survey import SurveySource
from sss_canonical_ros.replay import ReplayIncomplete, replay

pytestmark = pytest.mark.slow  # cross-process: Dask workers

LINES = 3


@pytest.fixture(scope="module")
def survey(tmp_path_factory, xtf_path):
    """``folder/bags/line_{0,1,2}`` (simulated) and ``folder/bags/cut.xtf`` (the real XTF cut
    in half: a corrupt input), the survey's params.yaml, and each input's single replay."""
    root = tmp_path_factory.mktemp("batch_survey")
    assert main(["simulate", "-o", str(root / "sim"), "--lines", str(LINES), "--pings", "120",
                 "--samples", "128", "--blocks", "5", "--no-pairs", "--quiet"]) == 0
    bags = root / "sim" / "bags"
    data = xtf_path.read_bytes()
    (bags / "cut.xtf").write_bytes(data[: len(data) // 2])
    params_file = root / "sim" / "params.yaml"
    params = load_parameter_file(params_file)
    refs = {}
    for name, src in [*((f"line_{i}", bags / f"line_{i}") for i in range(LINES)),
                      ("cut", bags / "cut.xtf")]:
        ref = root / "ref" / name
        ref.mkdir(parents=True)
        try:
            replay(SurveySource(src, params), ref / BAG, npz=ref / NPZ)
        except ReplayIncomplete:
            assert name == "cut"
        refs[name] = ref
    return {"bags": bags, "params": params_file, "refs": refs}


def _manifest(out: Path) -> dict:
    doc = json.loads((out / MANIFEST).read_text())
    return doc | {"by_name": {e["name"]: e for e in doc["inputs"]}}


def _assert_same_outputs(got: Path, want: Path) -> None:
    """The canonical bag's messages and every npz array equal the single replay's."""
    a, b = read_canonical(got / BAG), read_canonical(want / BAG)
    assert a[0].shape == b[0].shape and a[0].shape[0] > 0
    np.testing.assert_array_equal(a[0], b[0])  # NaN where NaN
    for x, y in zip(a[1:], b[1:], strict=True):
        np.testing.assert_array_equal(x, y)
    with np.load(got / NPZ) as za, np.load(want / NPZ) as zb:
        assert sorted(za.files) == sorted(zb.files)
        for k in za.files:
            np.testing.assert_array_equal(za[k], zb[k])


def _check_first_run(out: Path, survey: dict, workers: set[str] | None = None) -> dict:
    m = _manifest(out)
    by = m["by_name"]
    assert set(by) == {*(f"line_{i}" for i in range(LINES)), "cut", "missing"}
    for i in range(LINES):
        e = by[f"line_{i}"]
        assert (e["status"], e["reason"]) == ("ok", "")
        assert e["pings_read"] == e["pings_written"] == 120
        assert e["seconds"] > 0 and len(e["hash"]) == 64 and e["worker"].startswith("tcp://")
        _assert_same_outputs(out / f"line_{i}", survey["refs"][f"line_{i}"])
    cut = by["cut"]
    assert cut["status"] == "failed" and "truncated" in cut["reason"]
    assert "\n" not in cut["reason"] and cut["pings_read"] == 230
    # Its valid partial output is kept, marked failed, and equals the single replay's.
    _assert_same_outputs(out / "cut", survey["refs"]["cut"])
    assert json.loads((out / "cut" / DONE).read_text())["status"] == "failed"
    assert by["missing"]["status"] == "failed" and "does not exist" in by["missing"]["reason"]
    assert not (out / "missing").exists()
    assert m["counts"] == {"ok": 3, "failed": 2, "skipped": 0, "pending": 0}
    if workers is not None:
        assert {e["worker"] for e in m["inputs"] if e["worker"]} <= workers
    assert not list(out.glob("*.partial-*"))
    return m


def test_local_cluster_batch_equals_single_replays_and_reruns(survey, tmp_path, capfd):
    out = tmp_path / "out"
    args = ["batch", str(survey["bags"]), str(tmp_path / "missing"), "-o", str(out),
            "--params", str(survey["params"]), "--workers", "2"]
    assert main(args) == 1  # an input failed
    printed = capfd.readouterr()
    assert "dashboard http://127.0.0.1:" in printed.out
    fails = [ln for ln in printed.err.splitlines() if "failed" in ln]
    assert len(fails) == 2 and any("cut.xtf" in ln and "truncated" in ln for ln in fails)
    first = _check_first_run(out, survey)
    assert first["workers"] == 2 and first["interrupted"] is False

    # A worker killed mid-file left a partial folder; line_1 lost its npz: both are redone.
    stale = out / "line_2.partial-deadbeef"
    stale.mkdir()
    (stale / PARTIAL_MARK).touch()
    (out / "line_1" / NPZ).unlink()
    mtime0 = (out / "line_0" / NPZ).stat().st_mtime_ns
    assert main([*args[:-2], "--workers", "1", "-q"]) == 1
    by = _manifest(out)["by_name"]
    assert by["line_0"]["status"] == by["line_2"]["status"] == "skipped"
    assert by["line_0"]["pings_read"] == 120
    assert (out / "line_0" / NPZ).stat().st_mtime_ns == mtime0  # not rewritten
    assert by["line_1"]["status"] == "ok"
    _assert_same_outputs(out / "line_1", survey["refs"]["line_1"])
    assert by["cut"]["status"] == "failed"  # redone: incomplete outputs never count as done
    assert not stale.exists()

    # Other parameters: refused for the finished outputs (nothing is replaced unasked).
    assert main(["batch", str(survey["bags"] / "line_0"), "-o", str(out), "--params",
                 str(survey["params"]), "-p", "ground_resolution:=0.1", "-q"]) == 1
    e = _manifest(out)["by_name"]["line_0"]
    assert e["status"] == "failed" and "--overwrite" in e["reason"]
    _assert_same_outputs(out / "line_0", survey["refs"]["line_0"])


def test_bad_parameter_is_refused_before_any_cluster(survey, tmp_path, capfd):
    out = tmp_path / "out"
    rc = main(["batch", str(survey["bags"]), "-o", str(out), "-p", "ground_resolution:=-1"])
    assert rc == 1
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "ground_resolution" in err[0]
    assert not (out / MANIFEST).exists()


def test_foreign_folder_is_never_replaced(survey, tmp_path, capfd):
    out = tmp_path / "out"
    (out / "line_0").mkdir(parents=True)
    mine = out / "line_0" / "notes.txt"
    mine.write_text("the user's")
    rc = main(["batch", str(survey["bags"] / "line_0"), "-o", str(out), "--params",
               str(survey["params"]), "-q"])
    assert rc == 1 and mine.read_text() == "the user's"
    e = _manifest(out)["by_name"]["line_0"]
    assert e["status"] == "failed" and "not a batch output" in e["reason"]
    assert "not a batch output" in capfd.readouterr().err


def _start(cmd: list[str], log: Path) -> subprocess.Popen:
    return subprocess.Popen(cmd, stdout=log.open("w"), stderr=subprocess.STDOUT,
                            start_new_session=True)


def _stop(procs: list[subprocess.Popen]) -> None:
    """Workers first, then the scheduler: SIGTERM, and SIGKILL after 5 s."""
    for p in reversed(procs):
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
        try:
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


@pytest.fixture()
def dask_cluster(tmp_path):
    """A real ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1 (free ports,
    no dashboards), killed in teardown whatever happens."""
    dask = str(Path(sys.executable).with_name("dask"))
    sched_file = tmp_path / "scheduler.json"
    procs: list[subprocess.Popen] = []
    try:
        procs.append(_start([dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                             "--no-dashboard", "--scheduler-file", str(sched_file)],
                            tmp_path / "scheduler.log"))
        deadline = time.monotonic() + 60
        while not sched_file.exists() or not sched_file.read_text().strip():
            assert procs[0].poll() is None, (tmp_path / "scheduler.log").read_text()
            assert time.monotonic() < deadline, "the scheduler did not start"
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        for i in range(2):
            procs.append(_start([dask, "worker", address, "--host", "127.0.0.1", "--nthreads",
                                 "1", "--nworkers", "1", "--no-dashboard", "--no-nanny",
                                 "--name", f"w{i}"], tmp_path / f"worker{i}.log"))
        from distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
            workers = set(client.scheduler_info(n_workers=-1)["workers"])
        yield address, workers
    finally:
        _stop(procs)


def test_real_scheduler_with_two_workers(survey, tmp_path, dask_cluster):
    address, workers = dask_cluster
    out = tmp_path / "out"
    args = ["batch", str(survey["bags"]), str(tmp_path / "missing"), "-o", str(out),
            "--params", str(survey["params"]), "--scheduler", address, "-q"]
    assert main(args) == 1
    m = _check_first_run(out, survey, workers)
    assert m["scheduler"] == address and m["workers"] == 2
    assert main(args) == 1
    by = _manifest(out)["by_name"]
    assert [by[f"line_{i}"]["status"] for i in range(LINES)] == ["skipped"] * LINES


def test_ctrl_c_closes_the_cluster_and_leaves_a_valid_manifest(survey, tmp_path):
    """SIGINT to the batch's process group (as a terminal's Ctrl-C) mid-run."""
    many = tmp_path / "many"
    many.mkdir()
    for k in range(6):
        shutil.copytree(survey["bags"] / f"line_{k % LINES}", many / f"line_{k}")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "sss_canonical_ros.commands.main", "batch", str(many), "-o",
           str(out), "--params", str(survey["params"]), "--workers", "1", "-q"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while not any((out / f"line_{k}" / DONE).exists() for k in range(6)):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, err
    m = _manifest(out)
    assert m["interrupted"] is True
    statuses = {e["name"]: e["status"] for e in m["inputs"]}
    assert set(statuses.values()) <= {"ok", "failed"} and "ok" in statuses.values()
    interrupted = [e for e in m["inputs"] if e["status"] == "failed"]
    assert interrupted and all(e["reason"] == "interrupted before it finished"
                               for e in interrupted)
    assert not list(out.glob("*.partial-*"))  # nothing half-written counts, or stays
    assert all((out / e["name"] / DONE).exists() for e in m["inputs"] if e["status"] == "ok")
    # The rerun finishes the rest; every output equals its single replay.
    rerun = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert rerun.returncode == 0, rerun.stderr
    m = _manifest(out)
    assert {e["status"] for e in m["inputs"]} <= {"ok", "skipped"}
    assert sum(e["status"] == "skipped" for e in m["inputs"]) >= 1
    for k in range(6):
        _assert_same_outputs(out / f"line_{k}", survey["refs"][f"line_{k % LINES}"])


CHILD = "sss_canonical_ros.batch.child"


@pytest.fixture(scope="module")
def long_bag(tmp_path_factory):
    """One simulated bag long enough (1,500 pings) to be caught mid-file, and its params."""
    root = tmp_path_factory.mktemp("long")
    assert main(["simulate", "-o", str(root), "--lines", "1", "--pings", "1500", "--samples",
                 "128", "--no-pairs", "--quiet"]) == 0
    return root / "bags" / "line_0", load_parameter_file(root / "params.yaml")


def _children(pid: int) -> list[int]:
    """Live replay processes (batch/child.py) whose parent is ``pid``, read from /proc."""
    found = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z" and CHILD in cmd:
            found.append(int(d.name))
    return found


def _gone(pid: int) -> bool:
    try:
        return (Path(f"/proc/{pid}") / "stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


def _wait_for(what, timeout: float = 60.0):
    deadline = time.monotonic() + timeout
    while not (got := what()):
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.01)
    return got


def test_a_replay_process_killed_mid_file_fails_its_input_alone(long_bag, tmp_path):
    """The replay runs in a child process of the task (batch/child.py): killed mid-file, its
    input fails with the reason and leaves nothing that counts as done; the next try is whole."""
    src, params = long_bag
    out = tmp_path / "out"
    out.mkdir()
    task = InputTask(SurveySource(src, params), str(out), "line_0", "0" * 64)
    killed: list[int] = []

    def kill_mid_file() -> None:
        def writing():
            kids = _children(os.getpid())
            open_bags = list(out.glob(f"line_0.partial-*/canonical/{INCOMPLETE_MARKER}"))
            return kids if kids and open_bags else []
        kids = _wait_for(writing)
        os.kill(kids[0], signal.SIGKILL)
        killed.append(kids[0])

    killer = threading.Thread(target=kill_mid_file)
    killer.start()
    entry = run_input(task)
    killer.join()
    assert killed
    assert entry["status"] == "failed", entry
    assert "killed by signal 9" in entry["reason"] and "\n" not in entry["reason"]
    assert not (out / "line_0").exists() and not list(out.glob("line_0.partial-*"))
    entry = run_input(task)
    assert (entry["status"], entry["pings_read"], entry["pings_written"]) == ("ok", 1500, 1500)
    assert (out / "line_0" / DONE).is_file() and not list(out.glob("line_0.partial-*"))


def test_the_replay_process_dies_with_its_worker(long_bag, tmp_path):
    """A worker killed outright (SIGKILL: no cleanup of its own) takes its replay with it."""
    src, params = long_bag
    bag = tmp_path / BAG
    code = ("import pickle, sys; from sss_canonical_ros.batch.child import replay_in_child; "
            "replay_in_child(*pickle.loads(sys.stdin.buffer.read()))")
    worker = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE)
    try:
        assert worker.stdin is not None
        task = InputTask(SurveySource(src, params), str(tmp_path), "line_0", "0" * 64)
        worker.stdin.write(pickle.dumps((task, str(tmp_path))))
        worker.stdin.close()
        # Caught writing: its bag open (the marker is there until the bag is closed).
        kids = _wait_for(lambda: _children(worker.pid)
                         if (bag / INCOMPLETE_MARKER).exists() else [])
        worker.kill()
        worker.wait()
        _wait_for(lambda: _gone(kids[0]), timeout=5.0)
    finally:
        if worker.poll() is None:
            worker.kill()
            worker.wait()
    # Stopped mid-file, not finished: the bag was never closed.
    assert (bag / INCOMPLETE_MARKER).exists() and not (bag / "metadata.yaml").exists()
