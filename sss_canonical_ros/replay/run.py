"""The replay itself: a survey in, a canonical bag and its other outputs out."""

from __future__ import annotations

import signal
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from sss_canonical_ros.core.altitude import FUTURE_TOLERANCE
from sss_canonical_ros.core.parameters import validate_parameters
from sss_canonical_ros.errors import SssCanonicalError
from sss_canonical_ros.io.survey import Survey
from sss_canonical_ros.replay.batches import BatchWriter
from sss_canonical_ros.replay.outputs import check_paths, write_files
from sss_canonical_ros.replay.signals import StopSignals
from sss_canonical_ros.replay.summary import ReplayIncomplete, ReplayInterrupted, ReplaySummary

if TYPE_CHECKING:
    from sss_canonical_ros.io.bags import BagWriter

__all__ = ["replay"]


@contextmanager
def _bag(output: Path, overwrite: bool, summary: ReplaySummary) -> Iterator[BagWriter]:
    """The output bag, open; a bag that cannot be closed (a full disk: left partial, marked
    INCOMPLETE by io/bags.py) is told in the summary, not raised past the other outputs."""
    from sss_canonical_ros.io.bags import BagWriter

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
    figure: str | Path | None = None,
    progress: Callable[[int, int | None], None] | None = None,
    jobs: int = 1,
    xtf_pair: int = 0,
) -> ReplaySummary:
    """Replay ``source`` into the new bag ``output``; returns the summary.

    ``params`` are node parameters (as from the YAML file); a ``slant_resolution`` given there
    wins over the one an XTF, Sidescan or RawSonarImage input carries. Raises
    :class:`ReplayIncomplete` (with the summary) when the input fails part-way, after writing
    everything read before the fault, :class:`ReplayInterrupted` likewise on Ctrl-C, and
    SssCanonicalError on any other bad input.

    ``xtf_pair`` chooses the sidescan channel pair of a dual-frequency XTF file.

    ``jobs`` > 1 transforms the batches in that many worker processes while this one reads and
    writes (same rows, same order); the adaptive law learns across pings, so it runs in one.

    ``progress(pings read, pings in the survey or None)`` is called as the pings are read.

    ``figure`` draws the raw and canonical waterfalls as a labelled figure (metres across
    track, pings along track, colour bars); ``png``/``png_raw`` stay plain mono8 pictures.
    """
    if jobs < 1:
        raise SssCanonicalError(f"--jobs must be >= 1, got {jobs}")
    if png_width is not None and png_width < 1:
        raise SssCanonicalError(f"--png-width must be >= 1, got {png_width}")
    source, output = Path(source), Path(output)
    png, png_raw, npz, figure = (Path(p) if p is not None else None
                                 for p in (png, png_raw, npz, figure))
    given = dict(params or {})
    validate_parameters(given)  # a bad parameter is refused before any file is touched
    check_paths(source, output, (png, png_raw, npz, figure), overwrite)
    spools: dict[str, Path] = {}
    spooled = npz or png or figure
    if spooled is not None:
        spools["canonical"] = spooled.resolve().parent
    raw_spooled = png_raw or figure
    if raw_spooled is not None:
        spools["raw"] = raw_spooled.resolve().parent
    for d in spools.values():
        if not d.is_dir():
            raise SssCanonicalError(f"folder {d} does not exist")
    summary = ReplaySummary(output=str(output))
    interrupted = False
    start = time.perf_counter()
    with StopSignals() as stop, \
            Survey(source, ping_topic, altitude_topic, given, xtf_pair=xtf_pair) as survey:
        # The input may set sonar parameters itself (XTF header, bag metadata): those in use.
        config = survey.pipeline.config
        values: dict[str, object] = dict(survey.pipeline.parameters.as_dict())
        if jobs > 1 and config.lambertian_law == "adaptive":
            jobs = 1
            summary.notes.append("lambertian_law adaptive learns across pings: ran with --jobs 1")
        summary.source = survey.describe()
        summary.parameters = survey.parameter_line()
        values["parameter_sources"] = survey.parameter_sources()
        total = survey.ping_count
        with _bag(output, overwrite, summary) as bag:
            pipe = BatchWriter(survey.pipeline, bag, summary, waterfall, spools, jobs)
            pipe.from_navigation = survey.is_xtf
            summary.pose_source = survey.has_pose_source
            try:
                pings = iter(survey)
                while stop.signum is None:
                    t0 = time.perf_counter()
                    ping = next(pings, None)
                    summary.seconds["decode"] += time.perf_counter() - t0
                    if ping is None:
                        break
                    summary.pings_read += 1
                    pipe.crs = survey.crs  # known once the first pose has been read
                    if ping.ok:
                        summary.sonar_altitudes += ping.altitude_from == "sonar"
                        summary.topic_altitudes += ping.altitude_from == "topic"
                        pipe.add(ping)
                    else:
                        summary.skipped[ping.reason] = summary.skipped.get(ping.reason, 0) + 1
                    if progress is not None:
                        progress(summary.pings_read, total)
            except SssCanonicalError as e:
                summary.error = str(e)
            except KeyboardInterrupt:
                stop.signum = stop.signum or signal.SIGINT
            finally:
                if stop.signum is not None:
                    interrupted = True
                    summary.error = f"interrupted by {signal.Signals(stop.signum).name}"
                summary.messages_read = survey.messages_read
                if survey.altitudes_refused:
                    summary.notes.append(
                        f"{survey.altitudes_refused} altitude samples stamped more than "
                        f"{FUTURE_TOLERANCE:g} s after their log time were refused"
                    )
                summary.crs, summary.pose_ignored = survey.crs, survey.pose_ignored
                try:
                    pipe.finish()
                    write_files(pipe, summary, values, png, png_raw, npz, png_width, overwrite,
                                figure)
                except SssCanonicalError as e:  # a full disk: the first error is the one told
                    summary.error = summary.error or str(e)
                finally:
                    pipe.close()
    summary.total_seconds = time.perf_counter() - start
    lost = summary.pings_read - summary.pings_written - sum(summary.skipped.values())
    if lost > 0:
        summary.notes.append(f"{lost} pings read were not written (stopped before their batch)")
    if interrupted:
        raise ReplayInterrupted(summary, stop.signum or signal.SIGINT)
    if not summary.pings_written and summary.skipped.get("oversized_grid"):
        # Every ping was refused: the parameters cannot fit the pings this input holds.
        summary.error = summary.refusals["oversized_grid"]
        raise ReplayIncomplete(summary)
    if summary.error:
        raise ReplayIncomplete(summary)
    return summary
