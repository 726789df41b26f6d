"""The replay itself: a survey in, a canonical bag and its other outputs out."""

from __future__ import annotations

import signal
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from sss_canonical_ros.core.altitude import FUTURE_TOLERANCE
from sss_canonical_ros.core.enums import AltitudeSource, PingStatus
from sss_canonical_ros.core.parameters import validate_parameters
from sss_canonical_ros.errors import SssCanonicalError
from sss_canonical_ros.io.bags import BagWriter
from sss_canonical_ros.io.survey import Survey, SurveyPing, SurveySource
from sss_canonical_ros.replay.outputs import check_paths, write_files
from sss_canonical_ros.replay.signals import StopSignals
from sss_canonical_ros.replay.summary import ReplayIncomplete, ReplayInterrupted, ReplaySummary
from sss_canonical_ros.replay.writer import ChunkWriter

__all__ = ["replay"]


@contextmanager
def _bag(output: Path, overwrite: bool, summary: ReplaySummary) -> Iterator[BagWriter]:
    """The output bag, open; a bag that cannot be closed (a full disk: left partial, marked
    INCOMPLETE by io/bags.py) is told in the summary, not raised past the other outputs."""
    bag = BagWriter(output, overwrite=overwrite)
    bag.open()
    try:
        yield bag
    finally:
        try:
            bag.close()
        except SssCanonicalError as e:
            if summary.error:
                summary.notes.append(str(e))
            summary.error = summary.error or str(e)


@dataclass(frozen=True)
class _Outputs:
    """Every output of one replay, as asked for."""

    bag: Path
    overwrite: bool
    waterfall: bool
    png: Path | None
    png_raw: Path | None
    npz: Path | None
    png_width: int | None
    figure: Path | None

    @property
    def files(self) -> tuple[Path | None, ...]:
        return self.png, self.png_raw, self.npz, self.figure

    def spools(self) -> dict[str, Path]:
        """The folder each spool of rows goes to: beside the output that needs it."""
        spools: dict[str, Path] = {}
        spooled = self.npz or self.png or self.figure
        if spooled is not None:
            spools["canonical"] = spooled.resolve().parent
        raw_spooled = self.png_raw or self.figure
        if raw_spooled is not None:
            spools["raw"] = raw_spooled.resolve().parent
        for d in spools.values():
            if not d.is_dir():
                raise SssCanonicalError(f"folder {d} does not exist")
        return spools


class _Run:
    """One replay's reading loop and closing, over an open survey and output bag."""

    def __init__(self, survey: Survey, pipe: ChunkWriter, summary: ReplaySummary,
                 stop: StopSignals, progress: Callable[[int, int | None], None] | None) -> None:
        self.survey, self.pipe, self.summary = survey, pipe, summary
        self.stop, self.progress = stop, progress
        self.interrupted = False

    def read(self) -> None:
        """Every ping until the end, a fault (told in the summary) or a stop signal."""
        summary, total = self.summary, self.survey.ping_count
        try:
            pings = iter(self.survey)
            while self.stop.signum is None:
                t0 = time.perf_counter()
                ping = next(pings, None)
                summary.seconds["decode"] += time.perf_counter() - t0
                if ping is None:
                    break
                self._take(ping)
                if self.progress is not None:
                    self.progress(summary.pings_read, total)
        except SssCanonicalError as e:
            summary.error = str(e)
        except KeyboardInterrupt:
            self.stop.signum = self.stop.signum or signal.SIGINT

    def _take(self, ping: SurveyPing) -> None:
        summary = self.summary
        summary.pings_read += 1
        self.pipe.crs = self.survey.crs  # known once the first pose has been read
        if ping.ok:
            summary.sonar_altitudes += ping.altitude_from is AltitudeSource.SONAR
            summary.topic_altitudes += ping.altitude_from is AltitudeSource.TOPIC
            summary.bridged_altitudes += ping.altitude_bridged
            self.pipe.add(ping)
        else:
            summary.skipped[ping.reason] = summary.skipped.get(ping.reason, 0) + 1

    def close(self, values: dict[str, object], outputs: _Outputs) -> None:
        """The chunks in flight finished and every output written; a signal from here on is
        noted and ignored (closing is what keeps the outputs valid)."""
        summary, survey, stop = self.summary, self.survey, self.stop
        if stop.signum is not None:
            self.interrupted = True
            summary.error = f"interrupted by {signal.Signals(stop.signum).name}"
        summary.messages_read = survey.messages_read
        if survey.altitudes_refused:
            summary.notes.append(
                f"{survey.altitudes_refused} altitude samples stamped more than "
                f"{FUTURE_TOLERANCE:g} s after their log time were refused"
            )
        summary.crs, summary.pose_ignored = survey.crs, survey.pose_ignored
        try:
            self.pipe.finish()
            write_files(self.pipe, summary, values, outputs.png, outputs.png_raw, outputs.npz,
                        outputs.png_width, outputs.overwrite, outputs.figure)
        except SssCanonicalError as e:  # a full disk: the first error is the one told
            summary.error = summary.error or str(e)
        finally:
            self.pipe.close()


def _in_use(survey: Survey, summary: ReplaySummary, jobs: int) -> tuple[dict[str, object], int]:
    """The parameters in use (the input may set sonar parameters itself: XTF header, bag
    metadata) with their sources, into the summary; the jobs that can run."""
    values: dict[str, object] = dict(survey.pipeline.parameters.as_dict())
    if jobs > 1 and survey.pipeline.config.lambertian_law == "adaptive":
        jobs = 1
        summary.notes.append("lambertian_law adaptive learns across pings: ran with --jobs 1")
    summary.source = survey.describe()
    summary.parameters = survey.parameter_line()
    values["parameter_sources"] = survey.parameter_sources()
    return values, jobs


def _verdict(summary: ReplaySummary, run: _Run) -> ReplaySummary:
    """The summary, or the exception that carries it (stopped, failed part-way)."""
    lost = summary.pings_read - summary.pings_written - sum(summary.skipped.values())
    if lost > 0:
        summary.notes.append(f"{lost} pings read were not written (stopped before their chunk)")
    if run.interrupted:
        raise ReplayInterrupted(summary, run.stop.signum or signal.SIGINT)
    if not summary.pings_written and summary.skipped.get(PingStatus.OVERSIZED_GRID):
        # Every ping was refused: the parameters cannot fit the pings this input holds.
        summary.error = summary.refusals[PingStatus.OVERSIZED_GRID]
        raise ReplayIncomplete(summary)
    if summary.error:
        raise ReplayIncomplete(summary)
    return summary


def _path(p: str | Path | None) -> Path | None:
    return None if p is None else Path(p)


def replay(
    source: SurveySource | str | Path,
    output: str | Path,
    *,
    overwrite: bool = False,
    waterfall: bool = False,
    png: str | Path | None = None,
    png_raw: str | Path | None = None,
    npz: str | Path | None = None,
    png_width: int | None = None,
    figure: str | Path | None = None,
    progress: Callable[[int, int | None], None] | None = None,
    jobs: int = 1,
) -> ReplaySummary:
    """Replay ``source`` into the new bag ``output``; returns the summary.

    ``source`` says how to read the survey (:class:`~sss_canonical_ros.io.survey.
    SurveySource`: its node parameters, topics, XTF channel pair; a plain path: the defaults);
    a ``slant_resolution`` given there wins over the one an XTF, Sidescan or RawSonarImage
    input carries. Raises :class:`ReplayIncomplete` (with the summary) when the input fails
    part-way, after writing everything read before the fault, :class:`ReplayInterrupted`
    likewise on Ctrl-C, and SssCanonicalError on any other bad input.

    ``jobs`` > 1 transforms the chunks in that many worker processes while this one reads and
    writes (same rows, same order); the adaptive law learns across pings, so it runs in one.

    ``progress(pings read, pings in the survey or None)`` is called as the pings are read.

    ``figure`` draws the raw and canonical waterfalls as a labelled figure (metres across
    track, pings along track, colour bars); ``png``/``png_raw`` stay plain mono8 pictures.
    """
    if jobs < 1:
        raise SssCanonicalError(f"--jobs must be >= 1, got {jobs}")
    if png_width is not None and png_width < 1:
        raise SssCanonicalError(f"--png-width must be >= 1, got {png_width}")
    source = SurveySource.of(source)
    outputs = _Outputs(Path(output), overwrite, waterfall, _path(png), _path(png_raw),
                       _path(npz), png_width, _path(figure))
    validate_parameters(dict(source.params))  # a bad parameter is refused before any file
    check_paths(source.path, outputs.bag, outputs.files, overwrite)
    spools = outputs.spools()
    summary = ReplaySummary(output=str(outputs.bag))
    start = time.perf_counter()
    with StopSignals() as stop, Survey(source) as survey:
        values, jobs = _in_use(survey, summary, jobs)
        with _bag(outputs.bag, overwrite, summary) as bag:
            pipe = ChunkWriter(survey.pipeline, bag, summary, waterfall, spools, jobs)
            pipe.from_navigation = survey.is_xtf
            summary.pose_source = survey.has_pose_source
            run = _Run(survey, pipe, summary, stop, progress)
            try:
                run.read()
            finally:
                run.close(values, outputs)
    summary.total_seconds = time.perf_counter() - start
    return _verdict(summary, run)
