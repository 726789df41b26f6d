"""The batch itself: inputs found and checked here, one Dask task per input, the manifest
and the progress bars kept as tasks finish (docs/spec.md section 6)."""

from __future__ import annotations

import contextlib
import fcntl
import logging
import os
import shutil
import signal
import threading
import time
import uuid
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sss_canonical_ros.batch.inputs import BatchInput, InputTask, find_inputs, input_hash
from sss_canonical_ros.batch.manifest import MANIFEST, Entry, Manifest, Status
from sss_canonical_ros.batch.mosaic import BatchMosaic, batch_mosaic
from sss_canonical_ros.batch.tasks import (
    PARTIAL_MARK,
    OutputState,
    output_state,
    partial_folders,
    run_input,
)
from sss_canonical_ros.core.parameters import validate_parameters
from sss_canonical_ros.errors import SssCanonicalError
from sss_canonical_ros.io.survey import Survey, SurveySource
from sss_canonical_ros.mosaic.options import MosaicOptions
from sss_canonical_ros.replay.signals import StopSignals

__all__ = ["BatchInterrupted", "BatchSummary", "Progress", "batch"]

_LOCK = ".batch.lock"

#: ``progress(files done, files, pings read, pings to read or None)``.
Progress = Callable[[int, int, int, "int | None"], None]


@dataclass
class BatchSummary:
    """What a batch did: the manifest, where it ran, how long it took."""

    manifest: Manifest
    scheduler: str = ""
    dashboard: str = ""
    workers: int = 0
    seconds: float = 0.0
    notes: list[str] = field(default_factory=list)
    mosaic: BatchMosaic | None = None
    """``batch --mosaic``: its status, reason, size, CRS and the inputs left out."""

    @property
    def ok(self) -> bool:
        """No input failed (skipped ones count as ok), nor the mosaic if one was asked for."""
        inputs = all(e.status in (Status.OK, Status.SKIPPED) for e in self.manifest.entries)
        return inputs and (self.mosaic is None or self.mosaic.ok)

    def lines(self) -> list[str]:
        """The summary as printed: one line per failed input, then the totals."""
        entries = self.manifest.entries
        c = self.manifest.counts()
        read = sum(e.pings_read for e in entries if e.status is Status.OK)
        written = sum(e.pings_written for e in entries if e.status is Status.OK)
        rate = read / self.seconds if self.seconds > 0 else 0.0
        out = [f"failed  {e.reason if e.input in e.reason else f'{e.input}: {e.reason}'}"
               for e in entries if e.status is Status.FAILED]
        out += [f"note    {n}" for n in self.notes]
        if self.mosaic is not None:
            out += self.mosaic.lines()
        out += [
            f"inputs  {len(entries)}: ok {c['ok']}, failed {c['failed']}, skipped {c['skipped']}",
            f"pings   read {read}, written {written} (inputs run now)",
            f"manifest {self.manifest.path}",
            f"time    {self.seconds:.2f} s, {rate:.0f} pings/s on {self.workers} workers "
            f"({self.scheduler})",
        ]
        return out


class BatchInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM, SIGHUP): the cluster was closed and the manifest written;
    :attr:`summary` says what, :attr:`signum` which signal it was."""

    def __init__(self, summary: BatchSummary, signum: int = signal.SIGINT) -> None:
        super().__init__("interrupted")
        self.summary = summary
        self.signum = int(signum)


@contextlib.contextmanager
def _outdir_lock(outdir: Path) -> Iterator[None]:
    """One batch at a time writes an OUTDIR (two would take each other's partial folders)."""
    with open(outdir / _LOCK, "a") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as e:
            raise SssCanonicalError(f"another batch is writing {outdir}; wait for it to "
                                    "finish or choose another -o") from e
        yield


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored (and inherited so by worker processes started meanwhile): a Ctrl-C
    reaches the whole process group, and the batch, not each worker, decides what it does."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _remove_partials(outdir: Path, names: Iterable[str]) -> None:
    """Partial and moved-aside folders of these inputs (only those the batch marked)."""
    for name in names:
        for p in partial_folders(outdir, name):
            shutil.rmtree(p, ignore_errors=True)
        for p in outdir.glob(f"{name}.old-*"):
            if (p / PARTIAL_MARK).is_file():
                shutil.rmtree(p, ignore_errors=True)


def _ping_count(task: InputTask) -> int | None:
    """Pings on the input's ping topic, when its index says (bags); None otherwise."""
    try:
        with Survey(task.survey) as s:
            return s.ping_count
    except Exception:  # noqa: BLE001 - the task will fail with the reason
        return None


class _Pings:
    """Pings read and pings to read, over the inputs being run: from each input's index up
    front where it has one (bags), from its task as it runs, from its result when done."""

    def __init__(self, tasks: list[InputTask]) -> None:
        self._tasks = tasks
        self.counted: dict[str, int] = {}   # name -> pings in its index (counting thread)
        self.live: dict[str, tuple[int, int | None]] = {}  # name -> (read, total) (events)
        self.done: dict[str, int] = {}      # name -> pings read (results)

    def count(self, stop: threading.Event) -> None:
        """Read every input's index (in a thread: an archive's thousands take a while)."""
        for t in self._tasks:
            if stop.is_set():
                return
            n = _ping_count(t)
            if n is not None:
                self.counted[t.name] = n

    def on_event(self, event: tuple[float, dict]) -> None:
        """A task's progress event (Dask's client thread)."""
        msg = event[1]
        self.live[str(msg["name"])] = (int(msg["read"]), msg["total"])

    def totals(self) -> tuple[int, int | None]:
        read, total, known = 0, 0, True
        for t in self._tasks:
            live = self.live.get(t.name)
            if t.name in self.done:
                read += self.done[t.name]
                total += self.done[t.name]
                continue
            if live is not None:
                read += live[0]
            n = live[1] if live is not None and live[1] is not None else self.counted.get(t.name)
            if n is None:
                known = False
            else:
                total += n
        return read, (total if known else None)


def _start_cluster(scheduler: str | None, workers: int | None, dashboard: str):
    from distributed import Client, LocalCluster

    if scheduler:
        client = Client(scheduler, timeout="20s")
        return client, None
    n = workers or os.cpu_count() or 1
    with _sigint_ignored():
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=dashboard, silence_logs=logging.ERROR)
        client = Client(cluster)
    return client, cluster


def _close(client: object, cluster: object) -> None:
    with contextlib.suppress(Exception):
        client.close(timeout=10)  # type: ignore[attr-defined]
    if cluster is not None:
        with contextlib.suppress(Exception):
            cluster.close(timeout=10)  # type: ignore[attr-defined]


def _entry(inp: BatchInput, outdir: Path, source: SurveySource, overwrite: bool) -> Entry:
    """An input's manifest entry: pending (to run), skipped (done before) or failed (why)."""
    entry = Entry(input=str(inp.path), name=inp.name)
    if inp.missing:
        entry.status, entry.reason = Status.FAILED, inp.missing
        return entry
    try:
        entry.hash = input_hash(inp.path, source.params, source.reading)
    except SssCanonicalError as e:
        entry.status, entry.reason = Status.FAILED, str(e)
        return entry
    state, previous = output_state(outdir / inp.name, entry.hash)
    if state is OutputState.DONE and previous is not None:
        entry.status = Status.SKIPPED
        entry.reason = "outputs complete for this input and these parameters"
        entry.pings_read, entry.pings_written = previous.pings_read, previous.pings_written
        entry.worker, entry.output = previous.worker, inp.name
    elif state is OutputState.FOREIGN:
        entry.status = Status.FAILED
        entry.reason = f"{outdir / inp.name} exists and is not a batch output; " \
                       "refusing to replace it"
    elif state is OutputState.OTHER and not overwrite:
        entry.status = Status.FAILED
        entry.reason = (f"{outdir / inp.name} holds outputs of another input or other "
                        "parameters; use --overwrite to replace them, or another -o")
    return entry


def _prepare(inputs: list[BatchInput], outdir: Path, source: SurveySource,
             overwrite: bool) -> tuple[list[Entry], list[InputTask | None]]:
    """An entry per input, and a task for those to run (None for the rest)."""
    topic = f"sss-batch-progress-{uuid.uuid4().hex}"
    entries = [_entry(inp, outdir, source, overwrite) for inp in inputs]
    tasks: list[InputTask | None] = [
        InputTask(source.for_input(inp.path), str(outdir), inp.name, e.hash, overwrite,
                  topic) if e.status is Status.PENDING else None
        for inp, e in zip(inputs, entries, strict=True)]
    return entries, tasks


def _settle(entry: Entry, out: Path) -> None:
    """An input whose result never reached the batch (Ctrl-C): its output folder says."""
    state, marker = output_state(out / entry.name, entry.hash)
    if state is OutputState.DONE and marker is not None:
        entry.status, entry.worker, entry.output = Status.OK, marker.worker, entry.name
        entry.pings_read, entry.pings_written = marker.pings_read, marker.pings_written
        entry.seconds = round(marker.seconds, 3)
    else:
        entry.status, entry.reason = Status.FAILED, "interrupted before it finished"


class _Run:
    """The tasks of one batch on a cluster: submitted, their results put into the manifest as
    they finish, then the mosaic; a stop signal (SIGINT, SIGTERM, SIGHUP: noted, acted on
    between results) cancels them, and the manifest is written whatever happens."""

    def __init__(self, todo: list[tuple[Entry, InputTask]], summary: BatchSummary, out: Path,
                 progress: Progress | None) -> None:
        self.todo, self.summary, self.out, self.progress = todo, summary, out, progress
        self.manifest = summary.manifest
        self.tasks = [t for _, t in todo]
        self.pings = _Pings(self.tasks)
        self.futures: list[Any] = []
        self.counting = threading.Event()  # set: the counting thread stops
        self.signals = StopSignals()

    def run(self, client: Any, cluster: Any, on_start: Callable[[BatchSummary], None] | None,
            mosaic: MosaicOptions | None) -> None:
        """Every task, then the mosaic; BatchInterrupted on a stop signal."""
        interrupted = False
        with self.signals:
            try:
                self._started(client, on_start)
                self._gather(client)
                if mosaic is not None:
                    self.manifest.write()
                    self.summary.mosaic = batch_mosaic(client, self.manifest.entries, self.out,
                                                       mosaic, self._wait)
                    self.manifest.info["mosaic"] = self.summary.mosaic.to_json()
            except KeyboardInterrupt:
                interrupted = True
            finally:
                self._end(client, cluster, interrupted)
        if interrupted:
            raise BatchInterrupted(self.summary, self.signals.signum or signal.SIGINT)

    def _started(self, client: Any, on_start: Callable[[BatchSummary], None] | None) -> None:
        summary = self.summary
        summary.scheduler = str(client.scheduler.address)
        summary.dashboard = str(client.dashboard_link or "")
        summary.workers = len(client.scheduler_info(n_workers=-1)["workers"])
        self.manifest.info.update(scheduler=summary.scheduler, dashboard=summary.dashboard,
                                  workers=summary.workers)
        if on_start is not None:
            on_start(summary)
        if self.progress is not None and self.tasks:
            client.subscribe_topic(self.tasks[0].progress_topic, self.pings.on_event)
            threading.Thread(target=self.pings.count, args=(self.counting,),
                             daemon=True).start()

    def _gather(self, client: Any) -> None:
        """Submit every task; settle each entry as its result comes."""
        from distributed import as_completed

        by_key = {}
        for entry, task in self.todo:
            # pure=False: a rerun after a change on disk must run, whatever Dask remembers.
            fut = client.submit(run_input, task, key=f"batch-{task.name}-{task.hash[:12]}",
                                pure=False)
            by_key[fut.key] = entry
            self.futures.append(fut)
        files_total = len(self.manifest.entries)
        files_done = files_total - len(self.todo)
        finished = as_completed(self.futures)
        while not finished.is_empty():
            if self.signals.signum is not None:
                raise KeyboardInterrupt
            ready = finished.next_batch(block=False)
            for fut in ready:
                entry = by_key[fut.key]
                _settle_result(entry, fut)
                self.pings.done[entry.name] = entry.pings_read
                files_done += 1
            if ready:
                self.manifest.write(force=False)
            if self.progress is not None:
                self.progress(files_done, files_total, *self.pings.totals())
            if not ready:
                time.sleep(0.1)

    def _wait(self, futures: list[Any]) -> None:
        """Until every future is done; a stop signal raises KeyboardInterrupt."""
        while not all(f.done() for f in futures):
            if self.signals.signum is not None:
                raise KeyboardInterrupt
            time.sleep(0.1)

    def _end(self, client: Any, cluster: Any, interrupted: bool) -> None:
        """Cluster closed, every entry settled, the partial folders gone, the manifest written."""
        self.counting.set()
        with _sigint_ignored():  # a second Ctrl-C must not leave a half-written manifest
            if interrupted:
                with contextlib.suppress(Exception):
                    client.cancel(self.futures)
            _close(client, cluster)
            for entry, _ in self.todo:
                if entry.status is Status.PENDING:
                    _settle(entry, self.out)
            if not interrupted or cluster is not None:
                # No task of this batch runs any more (a remote one cancelled may still run,
                # so after Ctrl-C only local workers' partial folders are known to be no one's).
                _remove_partials(self.out, [t.name for t in self.tasks])
            self.manifest.info["interrupted"] = interrupted
            self.manifest.write()


def batch(
    source: SurveySource,
    outdir: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    overwrite: bool = False,
    progress: Progress | None = None,
    dashboard: str = "127.0.0.1:0",
    on_start: Callable[[BatchSummary], None] | None = None,
    mosaic: MosaicOptions | None = None,
) -> BatchSummary:
    """Replay every input of ``source`` (its paths: surveys, or folders searched for them; its
    parameters, topics and XTF pair for all) into ``outdir/<name>/`` on a Dask cluster;
    returns the summary.

    Without ``scheduler`` an embedded LocalCluster of ``workers`` processes (default: one
    per core, one thread each) runs the tasks; with it, the cluster at that address does
    (its workers must see ``outdir`` and the inputs under the same paths). A bad parameter is
    refused here (SssCanonicalError) before any task runs; a bad input fails alone.
    ``on_start(summary)`` is called once the cluster is up (the command prints the dashboard);
    ``progress(files done, files, pings read, pings to read or None while unknown)`` a few
    times a second (pings of the inputs being run: skipped ones are not read).
    ``mosaic`` also builds the mosaic of every input done, on the cluster (batch/mosaic.py);
    a bad mosaic option is refused before any task runs.
    Raises :class:`BatchInterrupted` on Ctrl-C after closing the cluster and writing the
    manifest.
    """
    if mosaic is not None:
        mosaic.check()
    if workers is not None and workers < 1:
        raise SssCanonicalError(f"--workers must be >= 1, got {workers}")
    validate_parameters(dict(source.params))  # a bad parameter: one line, before any cluster
    out = _outdir(outdir)
    start = time.perf_counter()
    found = find_inputs(source.paths, out)
    if not found:
        raise SssCanonicalError("no input given")
    with _outdir_lock(out):
        entries, tasks = _prepare(found, out, source, overwrite)
        manifest = Manifest(out / MANIFEST, entries, info={
            "outdir": str(out), "params": dict(source.params), "ping_topic": source.ping_topic,
            "altitude_topic": source.altitude_topic})
        summary = BatchSummary(manifest)
        # Left by a killed worker or an interrupted batch: no task of this OUTDIR runs now.
        _remove_partials(out, [i.name for i in found])
        manifest.write()
        todo = [(e, t) for e, t in zip(entries, tasks, strict=True) if t is not None]
        if not todo and mosaic is None:
            summary.scheduler = "nothing to run"
            summary.seconds = time.perf_counter() - start
            manifest.write()
            return summary
        client, cluster = _start_cluster(scheduler, workers, dashboard)
        _Run(todo, summary, out, progress).run(client, cluster, on_start, mosaic)
        summary.seconds = time.perf_counter() - start
        manifest.info["seconds"] = round(summary.seconds, 3)
        manifest.write()
    return summary


def _outdir(outdir: str | Path) -> Path:
    """OUTDIR, made if needed (absolute); SssCanonicalError when it is a file."""
    out = Path(outdir)
    if out.exists() and not out.is_dir():
        raise SssCanonicalError(f"{out} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    return out.resolve()


def _settle_result(entry: Entry, fut: object) -> None:
    """The entry of a finished task, from its result (or from why it has none)."""
    try:
        done = Entry.from_json(fut.result())  # type: ignore[attr-defined]
    except Exception as e:  # noqa: BLE001 - its worker died on it (KilledWorker), ...
        entry.status = Status.FAILED
        entry.reason = f"its worker failed: {type(e).__name__}: {' '.join(str(e).split())}"
        return
    entry.status, entry.reason, entry.worker = done.status, done.reason, done.worker
    entry.output = done.output
    entry.pings_read, entry.pings_written = done.pings_read, done.pings_written
    entry.seconds = round(done.seconds, 3)
