"""One input of a batch on a Dask worker: replay it into a partial folder, write the
completion marker last, then rename the folder into place (docs/spec.md section 6).

A worker killed mid-file leaves only ``OUTDIR/<name>.partial-XXXXXXXX/``, which no rerun counts
as done; ``OUTDIR/<name>/`` appears complete or not at all. A failed input's folder keeps the
valid partial output the replay wrote before the fault, with a marker saying it failed.
"""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from collections.abc import Callable
from enum import Enum
from pathlib import Path

from sss_canonical_ros.batch.child import replay_in_child
from sss_canonical_ros.batch.inputs import BAG, NPZ, InputTask
from sss_canonical_ros.batch.manifest import Entry, Status, write_json
from sss_canonical_ros.files import FileFormat, FileKind
from sss_canonical_ros.io.bags import INCOMPLETE_MARKER

__all__ = [
    "DONE",
    "PARTIAL_MARK",
    "OutputState",
    "output_state",
    "partial_folders",
    "run_input",
]

DONE = "batch.json"
"""The completion marker, written last: the input's manifest entry."""
_DONE_JSON = FileFormat(FileKind.JSON, ("input", "name", "status", "hash"), "batch marker")
PARTIAL_MARK = ".sss-batch-partial"
"""Written first into a partial folder: only folders holding it are ever removed."""


class OutputState(str, Enum):
    """What ``OUTDIR/<name>/`` holds before an input runs."""

    ABSENT = "absent"
    DONE = "done"        # complete, for this very input and parameters
    OTHER = "other"      # complete, for another input or other parameters
    FAILED = "failed"    # a batch's output of a failed run: redone
    FOREIGN = "foreign"  # not a batch's output: never touched


def _marker(folder: Path) -> Entry | None:
    try:
        return Entry.from_json(json.loads((folder / DONE).read_text()))
    except (OSError, ValueError, TypeError, KeyError):
        return None


def output_state(folder: Path, hash_: str) -> tuple[OutputState, Entry | None]:
    """The state of an input's output folder, and its marker when it has one."""
    if not folder.exists():
        return OutputState.ABSENT, None
    entry = _marker(folder) if folder.is_dir() else None
    if entry is None:
        return OutputState.FOREIGN, None
    if entry.status is not Status.OK:
        return OutputState.FAILED, entry
    bag = folder / BAG
    complete = ((bag / "metadata.yaml").is_file() and not (bag / INCOMPLETE_MARKER).exists()
                and (folder / NPZ).is_file())
    if not complete:
        return OutputState.FAILED, entry
    return (OutputState.DONE if entry.hash == hash_ else OutputState.OTHER), entry


def partial_folders(outdir: Path, name: str) -> list[Path]:
    """Partial folders of ``name`` left by a killed worker or an interrupted batch."""
    return sorted(p for p in outdir.glob(f"{name}.partial-*")
                  if p.is_dir() and (p / PARTIAL_MARK).is_file())


def _this_worker() -> object | None:
    try:
        from distributed import get_worker

        return get_worker()
    except (ImportError, ValueError):
        return None  # called outside a Dask worker (tests, one-off use)


def _reporter(worker: object | None, task: InputTask) -> Callable[[int, int | None], None] | None:
    """The child's progress (twice a second at most) as an event to the client."""
    if worker is None or not task.progress_topic:
        return None

    def report(read: int, total: int | None) -> None:
        worker.log_event(task.progress_topic,  # type: ignore[attr-defined]
                         {"name": task.name, "read": read, "total": total})

    return report


def _place(partial: Path, final: Path, overwrite: bool) -> str:
    """Rename the finished ``partial`` to ``final``; returns why not, or ''."""
    state, _ = output_state(final, "")
    if state is OutputState.FOREIGN:
        return f"{final} exists and is not a batch output; refusing to replace it"
    if state is OutputState.OTHER and not overwrite:
        return (f"{final} holds outputs of another input or other parameters; "
                "use --overwrite to replace them, or another -o")
    old = None
    if state is not OutputState.ABSENT:
        # A batch's own earlier output: moved aside, then removed once the new one is in place.
        old = Path(tempfile.mkdtemp(prefix=f"{final.name}.old-", dir=final.parent))
        (old / PARTIAL_MARK).touch()
        final.rename(old / "previous")
    partial.rename(final)
    (final / PARTIAL_MARK).unlink(missing_ok=True)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return ""


def run_input(task: InputTask) -> dict[str, object]:
    """Replay ``task.source`` into ``OUTDIR/<name>/`` (bag and npz) in a process of its own
    (batch/child.py says why); returns its manifest entry (as JSON). Never raises for a bad
    input: the entry says ``failed`` and why."""
    start = time.perf_counter()
    outdir = Path(task.outdir)
    worker = _this_worker()
    address = str(worker.address) if worker is not None else "local"  # type: ignore[attr-defined]
    entry = Entry(input=task.source, name=task.name, hash=task.hash, worker=address)
    partial = Path(tempfile.mkdtemp(prefix=f"{task.name}.partial-", dir=outdir))
    (partial / PARTIAL_MARK).write_text(json.dumps({"input": task.source, "hash": task.hash}))
    result = replay_in_child(task, partial, progress=_reporter(worker, task))
    entry.status = Status.OK if result.ok else Status.FAILED
    entry.reason = result.reason
    entry.pings_read, entry.pings_written = result.pings_read, result.pings_written
    entry.seconds = time.perf_counter() - start
    if not result.summarised or not (partial / BAG).exists():
        # Nothing written, or a child that died mid-file: nothing that could count as done.
        shutil.rmtree(partial, ignore_errors=True)
        return entry.to_json()
    entry.output = task.name
    write_json(partial / DONE, {**entry.to_json(), "summary": result.lines}, _DONE_JSON)
    why = _place(partial, outdir / task.name, task.overwrite)
    if why:
        shutil.rmtree(partial, ignore_errors=True)
        entry.status, entry.reason, entry.output = Status.FAILED, why, ""
    return entry.to_json()
