"""One input's replay in a process of its own, started and watched by its Dask task.

Why not in the worker itself: a Dask worker runs its event loop (heartbeats, the profiler every
10 ms, the memory monitor, the 20 ms tick) in a thread beside the task. Each of the numpy calls
that release the GIL, hundreds per ping, hands it to that thread, and the replay waits to get it
back: measured, ~4,000 GIL hand-overs and ~2x the CPU per file against a plain process. The
nanny's ``MALLOC_TRIM_THRESHOLD_=65536`` adds a page fault per page of every temporary above
128 KiB (~480,000 per 5,000-ping file). A child process has neither, whatever the cluster's
configuration; the task thread only waits on a pipe. It also gives every file a fresh heap,
returned whole to the system when the file is done, and a crash fails that input alone.

The child dies with its worker (``prctl(PR_SET_PDEATHSIG)`` and a watcher, as the replay's own
workers) and ignores the stop signals: the batch decides, and a killed child leaves only the
partial folder, which no rerun counts as done (docs/batch.md).

Protocol: the task (batch/inputs.py ``InputTask``) and the folder to write are pickled on the
child's stdin; the child writes JSON lines to the pipe
named by ``--report-fd``: ``{"read": n, "total": t}`` at most twice a second, then one
``{"result": {...}}``. Its stdout and stderr are not part of it (a library's warning cannot
break it); the tail of stderr is the reason when the child dies without a result.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import pickle
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from sss_canonical_ros.batch.inputs import BAG, NPZ, InputTask
from sss_canonical_ros.errors import SssCanonicalError
from sss_canonical_ros.replay import ReplayIncomplete, replay
from sss_canonical_ros.replay.signals import worker_init

__all__ = ["ChildResult", "replay_in_child"]

_REPORT_PERIOD = 0.5  # s between two progress lines
_STDERR_TAIL = 2000   # bytes of the child's stderr kept for the reason


@dataclass
class ChildResult:
    """How the child's replay ended: ``ok``, with the counts and the summary's lines."""

    ok: bool = False
    reason: str = ""
    pings_read: int = 0
    pings_written: int = 0
    lines: list[str] = field(default_factory=list)
    summarised: bool = False
    """The replay returned a summary (also for a replay that failed part-way)."""


def replay_in_child(task: InputTask, folder: str | Path,
                    progress: Callable[[int, int | None], None] | None = None) -> ChildResult:
    """Replay ``task``'s input into ``folder/canonical`` and ``folder/canonical.npz`` in a new
    Python process; ``progress(read, total)`` as it reports.

    Never raises for a bad input or a dead child: the result says why.

    >>> from sss_canonical_ros.io.survey import SurveySource
    >>> task = InputTask(SurveySource("/nonexistent.xtf"), "/tmp", "never", "0" * 64)
    >>> r = replay_in_child(task, "/tmp/never")
    >>> r.ok, "nonexistent" in r.reason
    (False, True)
    """
    # The worker's own import path, in its order (stdlib before site-packages), so the child
    # imports the very same code whether the package is installed, editable or on a path.
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    read_fd, write_fd = os.pipe()
    with tempfile.TemporaryFile() as stderr:
        try:
            child = subprocess.Popen(
                [sys.executable, "-m", "sss_canonical_ros.batch.child",
                 "--report-fd", str(write_fd), "--parent", str(os.getpid())],
                stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=stderr, env=env,
                pass_fds=(write_fd,), close_fds=True)
        except OSError as e:
            os.close(read_fd)
            os.close(write_fd)
            return ChildResult(reason=f"cannot start the replay process: {e}")
        os.close(write_fd)
        result = None
        try:
            assert child.stdin is not None
            with contextlib.suppress(BrokenPipeError):
                child.stdin.write(pickle.dumps((task, str(folder))))
                child.stdin.close()
            with os.fdopen(read_fd, "rb") as reports:
                result = _read_reports(reports, progress)
        finally:
            code = child.wait()
        if result is not None:
            return result
        return ChildResult(reason=_death(code, stderr))


def _read_reports(reports: IO[bytes],
                  progress: Callable[[int, int | None], None] | None) -> ChildResult | None:
    result = None
    for raw in reports:
        try:
            msg = json.loads(raw)
        except ValueError:
            continue
        if "result" in msg:
            result = ChildResult(**msg["result"])
        elif progress is not None:
            progress(int(msg["read"]), msg["total"])
    return result


def _death(code: int, stderr: IO[bytes]) -> str:
    """Why a child ended without a result, in one line."""
    stderr.seek(0, os.SEEK_END)
    stderr.seek(max(0, stderr.tell() - _STDERR_TAIL))
    tail = [ln for ln in stderr.read().decode(errors="replace").splitlines() if ln.strip()]
    how = f"killed by signal {-code}" if code < 0 else f"exit code {code}"
    return f"its replay process ended without a result ({how})" + \
        (f": {' '.join(tail[-1].split())}" if tail else "")


def _one_line(e: BaseException) -> str:
    text = " ".join(str(e).split())
    return text if isinstance(e, SssCanonicalError) else f"{type(e).__name__}: {text}"


def _run(task: InputTask, folder: Path,
         report: Callable[[dict[str, object]], None]) -> ChildResult:
    last = 0.0

    def progress(read: int, total: int | None) -> None:
        nonlocal last
        now = time.monotonic()
        if now - last >= _REPORT_PERIOD:
            last = now
            report({"read": read, "total": total})

    result = ChildResult()
    summary = None
    try:
        summary = replay(task.survey, folder / BAG, npz=folder / NPZ, progress=progress)
        result.ok = True
    except ReplayIncomplete as e:
        summary = e.summary
        result.reason = _one_line(e)
    except Exception as e:  # noqa: BLE001 - the reason goes back to the batch
        result.reason = _one_line(e)
    if summary is not None:
        result.summarised = True
        result.pings_read, result.pings_written = summary.pings_read, summary.pings_written
        result.lines = summary.lines()
    return result


def main(argv: list[str] | None = None) -> int:
    """The child: read the request, replay, report; exit 0 whenever a result was sent."""
    ap = argparse.ArgumentParser(prog="python -m sss_canonical_ros.batch.child")
    ap.add_argument("--report-fd", type=int, required=True)
    ap.add_argument("--parent", type=int, required=True)
    args = ap.parse_args(argv)
    worker_init(args.parent)  # the stop signals ignored; dies with the worker
    task, folder = pickle.load(sys.stdin.buffer)
    with os.fdopen(args.report_fd, "w", buffering=1) as out:
        def report(msg: dict[str, object]) -> None:
            out.write(json.dumps(msg) + "\n")

        result = _run(task, Path(folder), report)
        report({"result": vars(result)})
    return 0


if __name__ == "__main__":
    sys.exit(main())
