"""``sss-canonical replay``: a recorded survey through the node's core and altitude association.

INPUT (a rosbag2 folder with sqlite3 or MCAP storage, a bare ``.mcap``, or an ``.xtf``) is read
as a stream (:mod:`sss_canonical_ros.survey`); pings are transformed in batches of
:data:`BATCH` (same result as one by one, many times faster) and written to OUTPUT, a new
rosbag2 folder (MCAP, zstd) holding ``/sss/canonical`` with each input ping's header and log
time, and with ``--waterfall`` the ``/sss/waterfall`` frames the node would have published (in
bag time). ``--png``/``--png-raw`` draw the whole canonical/raw survey (newest ping in row 0,
as the node's waterfall), ``--npz`` saves the canonical array for SLAM and learning users.

Memory stays flat whatever the input's size: messages are read one at a time, and the rows
``--png``/``--npz`` need are spooled to a temporary file beside that output (only a PNG's final
uint8 picture is held in memory, as Pillow needs it whole).

Bad input: a truncated or corrupt INPUT stops the replay with a one-line error (exit 1) after
everything read before the fault has been written; OUTPUT is then a valid bag, and the summary
says how far it got. INPUT is opened read-only. Existing outputs are refused unless
``--overwrite``.

Python API: :func:`replay` (the command without the command line) and, re-exported from
:mod:`sss_canonical_ros.survey`, :func:`read_survey` and :class:`SurveyPing`::

    read_survey(path, ping_topic=None, altitude_topic=None, params=None) -> Iterator[SurveyPing]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sss_canonical_ros.cli import add_survey_options
from sss_canonical_ros.core import CanonicalTransform
from sss_canonical_ros.core.config import CanonicalConfig
from sss_canonical_ros.core.geometry import GroundGrid
from sss_canonical_ros.errors import SssCanonicalError
from sss_canonical_ros.io.pings import canonical_image_fields, mono8_image_fields
from sss_canonical_ros.params import (
    config_from_parameters,
    load_parameter_file,
    parse_override,
    validate_parameters,
)
from sss_canonical_ros.ping_stats import SKIP_REASONS
from sss_canonical_ros.progress import Progress
from sss_canonical_ros.survey import Survey, SurveyPing, read_survey

__all__ = [
    "BATCH",
    "CANONICAL_TOPIC",
    "WATERFALL_TOPIC",
    "ReplayIncomplete",
    "ReplayInterrupted",
    "ReplaySummary",
    "SurveyPing",
    "add_arguments",
    "read_survey",
    "replay",
    "resolve_parameters",
    "run",
]

CANONICAL_TOPIC = "/sss/canonical"
WATERFALL_TOPIC = "/sss/waterfall"
#: Pings transformed per call of the core.
BATCH = 256


@dataclass
class ReplaySummary:
    """What a replay did: counts, outputs, time split (s), and where it stopped if it did."""

    source: str = ""
    output: str = ""
    pings_read: int = 0
    pings_written: int = 0
    skipped: dict[str, int] = field(default_factory=lambda: dict.fromkeys(SKIP_REASONS, 0))
    waterfall_frames: int = 0
    sonar_altitudes: int = 0  # pings whose altitude came from the sonar (altitude_source)
    files: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    seconds: dict[str, float] = field(
        default_factory=lambda: {"decode": 0.0, "transform": 0.0, "write": 0.0}
    )
    total_seconds: float = 0.0
    messages_read: int = 0
    error: str | None = None

    def lines(self) -> list[str]:
        """The summary as printed."""
        skipped = sum(self.skipped.values())
        reasons = ", ".join(f"{k} {v}" for k, v in self.skipped.items() if v)
        rate = self.pings_read / self.total_seconds if self.total_seconds > 0 else math.nan
        split = ", ".join(f"{k} {v:.2f} s" for k, v in self.seconds.items())
        out = [
            f"input   {self.source}",
            f"pings   read {self.pings_read}, written {self.pings_written}, skipped {skipped}"
            + (f" ({reasons})" if reasons else ""),
            f"output  {self.output}: {CANONICAL_TOPIC} {self.pings_written} messages"
            + (f", {WATERFALL_TOPIC} {frames} frames" if (frames := self.waterfall_frames) else ""),
            *([f"altitude from the sonar on {n} pings"] if (n := self.sonar_altitudes) else []),
            *(f"wrote   {f}" for f in self.files),
            *(f"note    {n}" for n in self.notes),
            f"time    {self.total_seconds:.2f} s, {rate:.0f} pings/s ({split})",
        ]
        if self.error:
            out.append(f"stopped after {self.messages_read} input messages: {self.error}")
        return out


class ReplayIncomplete(SssCanonicalError):
    """The input failed part-way; :attr:`summary` says what was written before."""

    def __init__(self, summary: ReplaySummary) -> None:
        super().__init__(summary.error)
        self.summary = summary


class ReplayInterrupted(KeyboardInterrupt):
    """Ctrl-C: the output was closed (a valid bag); :attr:`summary` says what it holds."""

    def __init__(self, summary: ReplaySummary) -> None:
        super().__init__("interrupted")
        self.summary = summary


def resolve_parameters(
    params_file: str | Path | None, overrides: Sequence[str] = ()
) -> dict[str, object]:
    """The node parameters given: the ``--params`` file, then each ``-p NAME:=VALUE``, checked
    (ConfigError on the first refused value). Only the given names are returned."""
    given: dict[str, object] = {}
    if params_file is not None:
        given.update(load_parameter_file(params_file))
    for text in overrides:
        name, value = parse_override(text)
        given[name] = value
    validate_parameters(given)
    return given


# -- outputs besides the bag ------------------------------------------------------------------


class _RowSpool:
    """Rows of one width and type appended to an anonymous temporary file; read back mapped."""

    def __init__(self, directory: Path, width: int, dtype: np.dtype) -> None:
        self.width, self.dtype, self.count = width, np.dtype(dtype), 0
        self._file = tempfile.TemporaryFile(dir=directory, prefix=".sss-replay-")

    def append(self, rows: np.ndarray) -> None:
        self._file.write(np.ascontiguousarray(rows, dtype=self.dtype).tobytes())
        self.count += rows.shape[0]

    def array(self) -> np.ndarray:
        """``(count, width)``, memory-mapped (read-only)."""
        self._file.flush()
        if self.count == 0:
            return np.zeros((0, self.width), dtype=self.dtype)
        return np.memmap(self._file, dtype=self.dtype, mode="r", shape=(self.count, self.width))

    def close(self) -> None:
        self._file.close()


def _picture(rows: np.ndarray, width: int | None = None, block: int = 1024) -> np.ndarray:
    """``(N, w)`` rows oldest first -> uint8 picture newest first, scaled like the waterfall,
    its columns shrunk (box filter) to at most ``width`` if given, one row per ping."""
    from sss_canonical_ros.imaging import display_limits, to_mono8

    n = rows.shape[0]
    step = max(1, math.ceil(n / 512))
    limits = display_limits(np.asarray(rows[::step], dtype=np.float64))
    out = np.empty(rows.shape, dtype=np.uint8)
    for lo in range(0, n, block):
        hi = min(lo + block, n)
        out[n - hi : n - lo] = to_mono8(rows[lo:hi], limits=limits)[::-1]
    if width is not None and out.shape[1] > width:
        from PIL import Image

        # Columns only: the picture keeps one row per ping.
        out = np.asarray(Image.fromarray(out).resize((width, out.shape[0]), Image.Resampling.BOX))
    return out


def _check_paths(source: Path, output: Path, files: Sequence[Path | None], overwrite: bool) -> None:
    if not source.exists():
        raise SssCanonicalError(f"{source} does not exist")
    src = source.resolve()
    targets = [output, *[f for f in files if f is not None]]
    for target in targets:
        t = target.resolve()
        if t == src or src in t.parents or t in src.parents:
            raise SssCanonicalError(f"{target} would overwrite the input {source}; choose another")
    for f in files:
        if f is not None and f.exists() and not overwrite:
            raise SssCanonicalError(f"{f} exists; refusing to overwrite it (use --overwrite)")
    resolved = [t.resolve() for t in targets]
    if len(set(resolved)) != len(resolved):
        raise SssCanonicalError("the output bag, --png, --png-raw and --npz must differ")


# -- the pipeline ------------------------------------------------------------------------------


_WORKER_TRANSFORMS: dict[tuple, CanonicalTransform] = {}


def _worker_ignores_ctrl_c() -> None:
    # Ctrl-C reaches the whole process group: the main process stops and drains the workers.
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _transform_in_worker(config: CanonicalConfig, grid: object, rows: np.ndarray,
                         alts: np.ndarray) -> np.ndarray:
    """A batch through the core in a worker process (one transform kept per config and grid)."""
    key = (config, grid)
    transform = _WORKER_TRANSFORMS.get(key)
    if transform is None:
        transform = _WORKER_TRANSFORMS[key] = CanonicalTransform(config, grid=grid)
    return transform(rows, alts)


class _Pipeline:
    """Batches ok pings, transforms each batch, writes the rows and feeds the other outputs."""

    def __init__(self, config: CanonicalConfig, fixed_dr: bool, bag: object, values: Mapping,
                 summary: ReplaySummary, waterfall: bool, spool_dir: dict[str, Path],
                 jobs: int = 1) -> None:
        self.config, self.fixed_dr, self.bag, self.summary = config, fixed_dr, bag, summary
        self._jobs = jobs
        self._pool = None
        if jobs > 1:
            from concurrent.futures import ProcessPoolExecutor

            self._pool = ProcessPoolExecutor(max_workers=jobs, initializer=_worker_ignores_ctrl_c)
        self._inflight: deque = deque()
        self.values = values
        self._transforms: dict[float | None, CanonicalTransform] = {}
        self._grid = None
        self._batch: list[SurveyPing] = []
        self._key: tuple | None = None
        self._want_waterfall = waterfall
        self._waterfall = None
        self._next_frame_ns = -(2**63)
        self._frame_version = 0
        self._spool_dir = spool_dir
        self.canonical: _RowSpool | None = None
        self.raw: _RowSpool | None = None
        self.meta: dict[str, list] = {"stamps_ns": [], "log_times_ns": [], "altitudes": [],
                                      "slant_resolution": []}

    @property
    def grid(self) -> GroundGrid | None:
        """The ground grid of the run, once the first batch has fixed it."""
        return self._grid

    def _transform(self, dr: float | None) -> CanonicalTransform:
        key = None if (dr is None or self.fixed_dr) else dr
        t = self._transforms.get(key)
        if t is None:
            cfg = self.config if key is None else self.config.replace(slant_resolution=key)
            # Every transform shares the grid fixed by the first ping: one width for the run.
            t = CanonicalTransform(cfg, grid=self._grid)
            self._transforms[key] = t
        return t

    def add(self, ping: SurveyPing) -> None:
        key = (ping.row.shape[0], ping.row.dtype, ping.slant_resolution)
        if key != self._key and self._batch:
            self.flush()
        self._key = key
        self._batch.append(ping)
        if len(self._batch) >= BATCH:
            self.flush()

    def flush(self) -> None:
        """Transform the pending batch (here, or in a worker process with ``jobs`` > 1)."""
        batch = self._batch
        if not batch:
            return
        t0 = time.perf_counter()
        transform = self._transform(batch[0].slant_resolution)
        rows = np.stack([p.row for p in batch])
        alts = np.fromiter((p.altitude for p in batch), dtype=np.float64, count=len(batch))
        dr = transform.config.slant_resolution
        if self._pool is None:
            canonical = transform(rows, alts)
            self._batch = []  # only now: a Ctrl-C during the transform leaves it to finish()
            self._grid = transform.grid
            self.summary.seconds["transform"] += time.perf_counter() - t0
            self._write(batch, rows, canonical, dr)
            return
        # Fix the grid here so that every worker uses the same one.
        self._grid = transform.grid_for(rows.shape[1] // 2)
        future = self._pool.submit(_transform_in_worker, transform.config, self._grid, rows, alts)
        self._inflight.append((batch, rows, future, dr))
        self._batch = []
        self.summary.seconds["transform"] += time.perf_counter() - t0
        while len(self._inflight) > self._jobs:
            self._collect()

    def _collect(self) -> None:
        """Wait for the oldest batch in the workers and write it (batches stay in order)."""
        batch, rows, future, dr = self._inflight[0]
        t0 = time.perf_counter()
        canonical = future.result()
        self._inflight.popleft()
        self.summary.seconds["transform"] += time.perf_counter() - t0
        self._write(batch, rows, canonical, dr)

    def _write(self, batch: list[SurveyPing], rows: np.ndarray, canonical: np.ndarray,
               dr: float) -> None:
        t0 = time.perf_counter()
        bag = self.bag
        self._spool(batch, rows, canonical, dr)
        for p, row in zip(batch, canonical, strict=True):
            bag.write_image(CANONICAL_TOPIC, p.log_time_ns, p.stamp_ns, p.frame_id,
                            canonical_image_fields(row))
            self.summary.pings_written += 1
            if self._want_waterfall:
                self._waterfall_push(p, row)
        self.summary.seconds["write"] += time.perf_counter() - t0

    def _spool(self, batch: list[SurveyPing], rows: np.ndarray, canonical: np.ndarray,
               dr: float) -> None:
        if "canonical" in self._spool_dir:
            if self.canonical is None:
                self.canonical = _RowSpool(self._spool_dir["canonical"], canonical.shape[1],
                                           np.float32)
            self.canonical.append(canonical)
            self.meta["stamps_ns"].extend(p.stamp_ns for p in batch)
            self.meta["log_times_ns"].extend(p.log_time_ns for p in batch)
            self.meta["altitudes"].extend(p.altitude for p in batch)
            self.meta["slant_resolution"].extend([dr] * len(batch))
        if "raw" in self._spool_dir:
            if self.raw is None:
                self.raw = _RowSpool(self._spool_dir["raw"], rows.shape[1], rows.dtype)
            if rows.shape[1] == self.raw.width:
                self.raw.append(rows)
            elif "raw pings of another width" not in " ".join(self.summary.notes):
                self.summary.notes.append(
                    f"--png-raw shows only the raw pings of width {self.raw.width} "
                    f"(raw pings of another width, {rows.shape[1]}, were left out)"
                )

    def _waterfall_push(self, ping: SurveyPing, row: np.ndarray) -> None:
        from sss_canonical_ros.waterfall import Waterfall

        if self._waterfall is None:
            self._waterfall = Waterfall(int(self.values["waterfall_height"]), row.shape[0])
        self._waterfall.push(row, tag=ping)
        if ping.log_time_ns >= self._next_frame_ns:
            self._write_frame()
            self._next_frame_ns = ping.log_time_ns + int(1e9 / float(self.values["waterfall_rate"]))

    def _write_frame(self) -> None:
        snap = self._waterfall.picture()
        p = snap.tag  # the newest ping: the frame carries its header and log time
        self.bag.write_image(WATERFALL_TOPIC, p.log_time_ns, p.stamp_ns, p.frame_id,
                             mono8_image_fields(snap.rows))
        self._frame_version = snap.version
        self.summary.waterfall_frames += 1

    def finish(self) -> None:
        """Flush the last batch and the last waterfall frame, if it changed."""
        self.flush()
        while self._inflight:
            self._collect()
        if self._waterfall is not None and self._waterfall.version != self._frame_version:
            self._write_frame()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
        for spool in (self.canonical, self.raw):
            if spool is not None:
                spool.close()


def _write_npz(path: Path, pipe: _Pipeline, values: Mapping, overwrite: bool) -> None:
    grid = pipe.grid
    m = grid.n_bins if grid is not None else 0
    canonical = pipe.canonical.array() if pipe.canonical else np.zeros((0, 2 * m), np.float32)
    arrays = {
        "canonical": canonical,
        "stamps_ns": np.asarray(pipe.meta["stamps_ns"], dtype=np.int64),
        "log_times_ns": np.asarray(pipe.meta["log_times_ns"], dtype=np.int64),
        "altitudes": np.asarray(pipe.meta["altitudes"], dtype=np.float64),
        "slant_resolution": np.asarray(pipe.meta["slant_resolution"], dtype=np.float64),
        "ground_edges": grid.edges if grid is not None else np.zeros(0),
        "ground_centres": grid.centres if grid is not None else np.zeros(0),
        "display_offsets": grid.display_offsets if grid is not None else np.zeros(0),
        "params": np.array(json.dumps(dict(values), sort_keys=True)),
    }
    try:
        with open(path, "wb" if overwrite else "xb") as f:
            np.savez(f, **arrays)  # written in chunks from the memory-mapped spool
    except FileExistsError as e:
        raise SssCanonicalError(f"{path} exists; refusing to overwrite it (use --overwrite)") from e


def _write_files(pipe: _Pipeline, summary: ReplaySummary, values: Mapping, png: Path | None,
                 png_raw: Path | None, npz: Path | None, png_width: int | None,
                 overwrite: bool) -> None:
    """The PNG and NPZ outputs, from the spooled rows of the pings written."""
    from sss_canonical_ros.imaging import write_png

    for path, spool, what in ((png, pipe.canonical, "canonical"), (png_raw, pipe.raw, "raw")):
        if path is None:
            continue
        rows = spool.array() if spool is not None else None
        if rows is None or rows.shape[0] == 0:
            summary.notes.append(f"no {what} ping: {path} not written")
            continue
        picture = _picture(rows, png_width)
        write_png(path, picture, overwrite=overwrite)
        summary.files.append(f"{path} ({picture.shape[0]} x {picture.shape[1]})")
    if npz is not None:
        _write_npz(npz, pipe, values, overwrite)
        summary.files.append(f"{npz} ({summary.pings_written} canonical rows)")


def replay(
    source: str | Path,
    output: str | Path,
    *,
    params: Mapping[str, object] | None = None,
    ping_topic: str | None = None,
    altitude_topic: str | None = None,
    overwrite: bool = False,
    waterfall: bool = False,
    png: str | Path | None = None,
    png_raw: str | Path | None = None,
    npz: str | Path | None = None,
    png_width: int | None = None,
    progress: bool = False,
    jobs: int = 1,
) -> ReplaySummary:
    """Replay ``source`` into the new bag ``output``; returns the summary.

    ``params`` are node parameters (as from the YAML file); a ``slant_resolution`` given there
    wins over the one an XTF, Sidescan or RawSonarImage input carries. Raises
    :class:`ReplayIncomplete` (with the summary) when the input fails part-way, after writing
    everything read before the fault, :class:`ReplayInterrupted` likewise on Ctrl-C, and
    SssCanonicalError on any other bad input.

    ``jobs`` > 1 transforms the batches in that many worker processes while this one reads and
    writes (same rows, same order); the adaptive law learns across pings, so it runs in one.
    """
    from sss_canonical_ros.io.bags import BagWriter

    if jobs < 1:
        raise SssCanonicalError(f"--jobs must be >= 1, got {jobs}")
    if png_width is not None and png_width < 1:
        raise SssCanonicalError(f"--png-width must be >= 1, got {png_width}")
    source, output = Path(source), Path(output)
    png, png_raw, npz = (Path(p) if p is not None else None for p in (png, png_raw, npz))
    given = dict(params or {})
    values = validate_parameters(given)
    config = config_from_parameters(values)
    _check_paths(source, output, (png, png_raw, npz), overwrite)
    spools: dict[str, Path] = {}
    if png is not None or npz is not None:
        spools["canonical"] = (npz or png).resolve().parent
    if png_raw is not None:
        spools["raw"] = png_raw.resolve().parent
    for d in spools.values():
        if not d.is_dir():
            raise SssCanonicalError(f"folder {d} does not exist")
    summary = ReplaySummary(output=str(output))
    interrupted = False
    if jobs > 1 and config.lambertian_law == "adaptive":
        jobs = 1
        summary.notes.append("lambertian_law adaptive learns across pings: ran with --jobs 1")
    start = time.perf_counter()
    with Survey(source, ping_topic, altitude_topic, given) as survey:
        summary.source = survey.describe()
        bar = Progress("replay", survey.ping_count, progress)
        with BagWriter(output, overwrite=overwrite) as bag:
            pipe = _Pipeline(config, "slant_resolution" in given, bag, values, summary,
                             waterfall, spools, jobs)
            try:
                pings = iter(survey)
                while True:
                    t0 = time.perf_counter()
                    ping = next(pings, None)
                    summary.seconds["decode"] += time.perf_counter() - t0
                    if ping is None:
                        break
                    summary.pings_read += 1
                    if ping.ok:
                        summary.sonar_altitudes += ping.altitude_from == "sonar"
                        pipe.add(ping)
                    else:
                        summary.skipped[ping.reason] = summary.skipped.get(ping.reason, 0) + 1
                    bar.update(summary.pings_read)
            except SssCanonicalError as e:
                summary.error = str(e)
            except KeyboardInterrupt:
                interrupted = True
                summary.error = "interrupted"
            finally:
                summary.messages_read = survey.messages_read
                bar.close()
                try:
                    pipe.finish()
                    _write_files(pipe, summary, values, png, png_raw, npz, png_width, overwrite)
                finally:
                    pipe.close()
    summary.total_seconds = time.perf_counter() - start
    lost = summary.pings_read - summary.pings_written - sum(summary.skipped.values())
    if lost > 0:
        summary.notes.append(f"{lost} pings read were not written (interrupted)")
    if interrupted:
        raise ReplayInterrupted(summary)
    if summary.error:
        raise ReplayIncomplete(summary)
    return summary


# -- the command line -------------------------------------------------------------------------


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``sss-canonical replay``."""
    parser.description = (
        "Replay a recorded survey (rosbag2 folder with sqlite3 or MCAP storage, bare .mcap, or "
        ".xtf) through the canonical transform into a new rosbag2 (MCAP, zstd) bag holding "
        f"{CANONICAL_TOPIC}."
    )
    parser.add_argument("input", metavar="INPUT", type=Path,
                        help="rosbag2 folder, .mcap or .xtf file (read only)")
    parser.add_argument("-o", "--output", metavar="OUTPUT", type=Path, required=True,
                        help="new rosbag2 folder to write (refused if it exists)")
    add_survey_options(parser)
    parser.add_argument("--waterfall", action="store_true",
                        help=f"also write {WATERFALL_TOPIC} frames as the node publishes them")
    parser.add_argument("--png", metavar="FILE", type=Path,
                        help="write the whole canonical waterfall as a PNG (newest ping on top)")
    parser.add_argument("--png-raw", metavar="FILE", type=Path,
                        help="write the whole raw waterfall as a PNG")
    parser.add_argument("--png-width", metavar="PX", type=int,
                        help="shrink the PNGs to at most PX columns (one row per ping kept)")
    parser.add_argument("--npz", metavar="FILE", type=Path,
                        help="write the canonical array, stamps, altitudes and ground grid (.npz)")
    parser.add_argument("-j", "--jobs", type=int, default=1, metavar="N",
                        help="transform in N worker processes (default 1: in this process)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace existing outputs")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no progress bar and no summary (errors still go to stderr)")


def run(args: argparse.Namespace) -> int:
    """``sss-canonical replay``; returns the exit code (bad input raises SssCanonicalError)."""
    given = resolve_parameters(args.params, args.param)
    try:
        summary = replay(
            args.input, args.output, params=given, ping_topic=args.ping_topic,
            altitude_topic=args.altitude_topic, overwrite=args.overwrite,
            waterfall=args.waterfall, png=args.png, png_raw=args.png_raw, npz=args.npz,
            png_width=args.png_width, progress=not args.quiet and sys.stdout.isatty(),
            jobs=args.jobs,
        )
    except (ReplayIncomplete, ReplayInterrupted) as e:
        if not args.quiet:
            print("\n".join(e.summary.lines()))
        raise
    if not args.quiet:
        print("\n".join(summary.lines()))
    return 0
