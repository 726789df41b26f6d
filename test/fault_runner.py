"""Run many ``sss-canonical`` command lines as real processes, cheaply: for the fault tests.

``python test/fault_runner.py JOBS.json RESULTS.json`` imports the command line once, then for
each job (``{"argv": [...], "timeout": s}``) forks a child that runs
``sss_canonical_ros.commands.main.main(argv)`` exactly as the console script does (with
``"node": true``, the live node's ``sss_canonical_ros.ros.node.main``), with its
stdin closed and its stdout and stderr in files; the parent waits up to ``timeout`` and kills a
child that hangs. An exception escaping ``main`` is printed as Python prints it (a traceback)
and exits 70, so the tests see it. Each result: ``exit``, ``hung``, ``stdout``, ``stderr``,
``seconds``.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import tempfile
import time
import traceback


def _child(argv: list[str], out_path: str, err_path: str, node: bool = False) -> None:
    code = 70
    try:
        fd_in = os.open(os.devnull, os.O_RDONLY)
        os.dup2(fd_in, 0)
        with open(out_path, "wb", buffering=0) as out, open(err_path, "wb", buffering=0) as err:
            os.dup2(out.fileno(), 1)
            os.dup2(err.fileno(), 2)
        sys.stdout = open(1, "w", closefd=False)  # noqa: SIM115
        sys.stderr = open(2, "w", closefd=False)  # noqa: SIM115
        signal.signal(signal.SIGINT, signal.default_int_handler)
        if node:  # the live node's own entry point, as the sss_canonical_node script runs it
            from sss_canonical_ros.ros.node import main as node_main

            def main(argv: list[str]) -> int:
                return node_main(["sss_canonical_node", *argv])
        else:
            from sss_canonical_ros.commands.main import main

        try:
            code = int(main(argv))
        except SystemExit as e:  # argparse
            code = e.code if isinstance(e.code, int) else 2
        except BaseException:
            traceback.print_exc()
            code = 70
        sys.stdout.flush()
        sys.stderr.flush()
    finally:
        os._exit(code)


def _warm_up() -> None:
    """Import once, before forking, what every replay imports late (a child then starts in
    milliseconds instead of a second)."""
    import importlib

    for name in ("sss_canonical_ros.commands.main", "sss_canonical_ros.commands.replay",
                 "sss_canonical_ros.replay", "sss_canonical_ros.io.bags",
                 "sss_canonical_ros.io.xtf", "sss_canonical_ros.render.waterfall",
                 "sss_canonical_ros.render.mono8", "rosbags.highlevel", "rosbags.rosbag2",
                 "rosbags.typesys", "mcap.reader", "mcap.stream_reader", "PIL.Image",
                 "PIL.PngImagePlugin", "pyxtf", "concurrent.futures.process", "yaml",
                 "rclpy", "sss_canonical_ros.ros.node"):  # imported, never initialised
        try:
            importlib.import_module(name)
        except ImportError:
            pass
    from sss_canonical_ros.io import bags

    bags._typestore()


def run(jobs: list[dict]) -> list[dict]:
    """Each job in its own forked process; see the module docstring."""
    _warm_up()

    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, job in enumerate(jobs):
            out_path, err_path = os.path.join(tmp, f"{i}.out"), os.path.join(tmp, f"{i}.err")
            start = time.monotonic()
            pid = os.fork()
            if pid == 0:
                _child(job["argv"], out_path, err_path, bool(job.get("node")))
            deadline = start + float(job.get("timeout", 30.0))
            hung, status = False, 0
            while True:
                done, status = os.waitpid(pid, os.WNOHANG)
                if done:
                    break
                if time.monotonic() > deadline:
                    hung = True
                    os.kill(pid, signal.SIGKILL)
                    os.waitpid(pid, 0)
                    break
                time.sleep(0.005)
            code = os.waitstatus_to_exitcode(status) if not hung else None
            with open(err_path, errors="replace") as f:
                err = f.read()
            with open(out_path, errors="replace") as f:
                out = f.read()
            results.append({"exit": code, "hung": hung, "stderr": err, "stdout": out,
                            "seconds": time.monotonic() - start})
    return results



def run_in_subprocess(jobs: list[dict], workdir: str, timeout: float = 300.0) -> list[dict]:
    """:func:`run` in a fresh interpreter (not the test process, which may hold DDS threads)."""
    import subprocess

    todo, done = os.path.join(workdir, "jobs.json"), os.path.join(workdir, "results.json")
    with open(todo, "w") as f:
        json.dump(jobs, f)
    subprocess.run([sys.executable, os.path.abspath(__file__), todo, done], check=True,
                   timeout=timeout)
    with open(done) as f:
        return json.load(f)


if __name__ == "__main__":
    with open(sys.argv[1]) as f:
        todo = json.load(f)
    with open(sys.argv[2], "w") as f:
        json.dump(run(todo), f)
