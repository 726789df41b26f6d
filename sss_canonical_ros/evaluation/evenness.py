"""How evenly each Lambertian law flattens a survey across incidence (``sss-canonical
evenness``).

The metric: stream the survey through the canonical transform once per law; bin every
canonical bin of every ping by its incidence angle ``arctan(g / h)`` (ground range ``g`` of the
bin centre, the ping's altitude ``h``) into 5 degree bins from ``nadir_angle_deg`` to 85
degrees; take the mean of the canonical values in each angle bin; the evenness is the
coefficient of variation (population standard deviation / mean) of those means. 0 is a
perfectly flat waterfall; a law that darkens the near range and brightens the far range scores
high. Pings without an altitude are skipped, as in replay.

:func:`measure_evenness` gives an :class:`EvennessReport` (its table, :meth:`~EvennessReport.
write_json` the same numbers); :func:`evenness_figure` plots the mean per angle bin of every law.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sss_canonical_ros.core import CanonicalConfig, GroundGrid
from sss_canonical_ros.core.chunks import Chunker, PingChunk
from sss_canonical_ros.core.enums import PingStatus
from sss_canonical_ros.core.parameters import validate_parameters
from sss_canonical_ros.core.pipeline import PingPipeline, TransformSet
from sss_canonical_ros.errors import GridError, SssCanonicalError
from sss_canonical_ros.files import FileFormat, FileKind, write_whole
from sss_canonical_ros.io.survey import Survey, SurveyPing, SurveySource
from sss_canonical_ros.render.plots import Series, line_figure
from sss_canonical_ros.render.table import fields, table

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "ANGLE_STEP_DEG",
    "EVENNESS_JSON",
    "LAWS",
    "MAX_ANGLE_DEG",
    "AngleProfile",
    "EvennessReport",
    "evenness_figure",
    "measure_evenness",
]

#: The laws compared, in the order reported.
LAWS: tuple[str, ...] = ("none", "cos", "cos2", "cot", "adaptive")
ANGLE_STEP_DEG = 5.0
MAX_ANGLE_DEG = 85.0
_CHUNK = 64  # pings per chunk (core/chunks.py): each is run through every law


class AngleProfile:
    """Streaming mean of canonical values per incidence-angle bin.

    Args:
        grid: the canonical grid of the rows to be added.
        low_deg, high_deg, step_deg: the angle bins ``[low + k*step, low + (k+1)*step)``
            up to ``high_deg``.
    """

    def __init__(self, grid: GroundGrid, low_deg: float, high_deg: float = MAX_ANGLE_DEG,
                 step_deg: float = ANGLE_STEP_DEG) -> None:
        n_bins = max(1, math.ceil((high_deg - low_deg) / step_deg - 1e-9))
        self.edges = low_deg + step_deg * np.arange(n_bins + 1)
        self.edges[-1] = min(self.edges[-1], high_deg)
        self._ground = np.abs(grid.display_offsets)  # (2m,)
        self._sum = np.zeros(n_bins)
        self._count = np.zeros(n_bins)

    def add(self, canonical: np.ndarray, altitudes: np.ndarray) -> None:
        """Add ``(N, 2m)`` canonical rows seen from ``(N,)`` altitudes (m)."""
        h = np.asarray(altitudes, dtype=np.float64)[:, np.newaxis]
        angle = np.degrees(np.arctan(self._ground[np.newaxis, :] / h))
        k = np.searchsorted(self.edges, angle, side="right") - 1
        use = np.isfinite(canonical) & (k >= 0) & (k < self._sum.size)
        self._sum += np.bincount(k[use], weights=canonical[use], minlength=self._sum.size)
        self._count += np.bincount(k[use], minlength=self._sum.size)

    @property
    def means(self) -> np.ndarray:
        """``(bins,)`` mean per angle bin, NaN where a bin got nothing."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self._count > 0, self._sum / self._count, np.nan)

    @property
    def coefficient_of_variation(self) -> float:
        """Population std / mean of the angle-bin means that have data (NaN with none)."""
        m = self.means
        m = m[np.isfinite(m)]
        return float(m.std() / m.mean()) if m.size and m.mean() != 0 else math.nan


#: The ``--json`` of ``evenness``, as ``--overwrite`` knows one this package wrote.
EVENNESS_JSON = FileFormat(FileKind.JSON, ("source", "cv", "means", "lambertian_law_in_use"),
                           "JSON of evenness")


@dataclass
class EvennessReport:
    """The evenness of every law over one survey."""

    source: str
    pings_used: int = 0
    skipped: dict[PingStatus, int] = field(default_factory=dict)
    angle_edges_deg: list[float] = field(default_factory=list)
    cv: dict[str, float] = field(default_factory=dict)
    means: dict[str, list[float]] = field(default_factory=dict)
    parameters: dict[str, object] = field(default_factory=dict)
    parameter_sources: dict[str, str] = field(default_factory=dict)
    default_law: str = ""  # lambertian_law in use (what replay and the node would apply)

    def lines(self) -> list[str]:
        """The summary and table printed by the command."""
        edges = self.angle_edges_deg
        skipped = sum(self.skipped.values())
        reasons = ", ".join(f"{k} {v}" for k, v in self.skipped.items() if v)
        out = fields([
            ("input", self.source),
            ("pings", f"{self.pings_used} used, {skipped} skipped"
             + (f" ({reasons})" if reasons else "")),
            ("CV", f"coefficient of variation of the mean per {ANGLE_STEP_DEG:g} deg incidence "
             f"bin, {edges[0]:g} to {edges[-1]:g} deg (0 = flat)"),
            ("bins", "mean per bin / the law's overall mean, by bin start (deg)"),
        ])
        rows = []
        for law, cv in self.cv.items():
            m = np.asarray(self.means[law], dtype=float)
            rel = m / np.nanmean(m) if np.isfinite(m).any() else m
            mark = "  <- lambertian_law in use" if law == self.default_law else ""
            rows.append([law + mark, f"{cv:.3f}", *(f"{v:.2f}" for v in rel)])
        header = ["law", "CV", *(f"{lo:g}" for lo in edges[:-1])]
        return [*out, "", table(header, rows)]

    def as_dict(self) -> dict[str, object]:
        """The numbers, JSON-ready (NaN written as null)."""
        def clean(v: float) -> float | None:
            return None if not math.isfinite(v) else float(v)
        return {
            "source": self.source, "pings_used": self.pings_used, "skipped": self.skipped,
            "angle_edges_deg": self.angle_edges_deg,
            "cv": {k: clean(v) for k, v in self.cv.items()},
            "means": {k: [clean(x) for x in v] for k, v in self.means.items()},
            "parameters": self.parameters, "parameter_sources": self.parameter_sources,
            "lambertian_law_in_use": self.default_law,
        }

    def write_json(self, path: str | Path, overwrite: bool = False) -> Path:
        """:meth:`as_dict` as ``path`` (indented), written whole (sss_canonical_ros.files)."""
        text = json.dumps(self.as_dict(), indent=2) + "\n"
        return write_whole(path, lambda f: f.write(text), EVENNESS_JSON, overwrite, text=True)


class _Law:
    """One law's transforms (core.pipeline.TransformSet: one grid for the run) and profile."""

    def __init__(self, config: CanonicalConfig) -> None:
        self.config = config
        self.transforms = TransformSet(config)
        self.profile: AngleProfile | None = None

    def add(self, rows: np.ndarray, alts: np.ndarray, dr: float,
            rolls: np.ndarray | None = None) -> None:
        canonical = self.transforms(rows, alts, dr, rolls)
        if self.profile is None:
            assert self.transforms.grid is not None  # fixed by the call above
            self.profile = AngleProfile(self.transforms.grid, self.config.nadir_angle_deg)
        self.profile.add(canonical, alts)


class _Runs:
    """Every law's run over the ok pings, fed in chunks of one layout and slant resolution
    (core/chunks.py, as the replay gathers them: a chunk that would fix an oversized grid is
    counted as ``oversized_grid``, as the replay counts it)."""

    def __init__(self, report: EvennessReport, pipeline: PingPipeline,
                 runs: dict[str, _Law]) -> None:
        self.report, self.runs = report, runs
        self.chunker: Chunker[SurveyPing] = Chunker(pipeline, self._refused, _CHUNK)

    def _refused(self, pings: int, error: GridError) -> None:
        reason = PingStatus.OVERSIZED_GRID
        self.report.skipped[reason] = self.report.skipped.get(reason, 0) + pings

    def _use(self, chunks: Iterator[PingChunk[SurveyPing]]) -> None:
        for c in chunks:  # the pipeline's slant resolution and rolls (use_attitude)
            for run_ in self.runs.values():
                run_.add(c.rows, c.altitudes, c.slant_resolution, c.rolls)
            self.report.pings_used += len(c.pings)

    def add(self, ping: SurveyPing) -> None:
        self._use(self.chunker.add(ping))

    def flush(self) -> None:
        self._use(self.chunker.flush())


def _start(report: EvennessReport, survey: Survey, laws: Sequence[str]) -> _Runs:
    """The parameters in use (the input's own, XTF header or bag metadata, under the given)
    into the report, and a run per law."""
    values, base = survey.pipeline.parameters.as_dict(), survey.pipeline.config
    report.parameters = {k: v for k, v in values.items()
                         if k in CanonicalConfig.field_names() and k != "lambertian_law"}
    report.parameter_sources = survey.parameter_sources()
    report.default_law = str(values["lambertian_law"])
    report.source = survey.describe()
    runs = {law: _Law(base.replace(lambertian_law=law)) for law in laws}
    return _Runs(report, survey.pipeline, runs)


def measure_evenness(
    source: SurveySource | str | Path,
    laws: Sequence[str] = LAWS,
    progress: Callable[[int, int | None], None] | None = None,
) -> EvennessReport:
    """The evenness of ``laws`` over the survey ``source`` (bag folder, ``.mcap`` or ``.xtf``).

    Its parameters are node parameters; ``lambertian_law`` in them is ignored (every law in
    ``laws`` is run). A ``slant_resolution`` given there wins over the input's own.
    ``progress(pings read, pings in the survey or None)`` is called as the pings are read.
    """
    source = SurveySource.of(source)
    validate_parameters(dict(source.params))
    report = EvennessReport(source=str(source.path))
    with Survey(source, progress=progress) as survey:
        runs = _start(report, survey, laws)
        for ping in survey:
            if not ping.ok:
                report.skipped[ping.reason] = report.skipped.get(ping.reason, 0) + 1
                continue
            runs.add(ping)
        runs.flush()
    if report.pings_used == 0:
        raise SssCanonicalError(f"{source.path}: no ping with an altitude, nothing to measure")
    for law, run_ in runs.runs.items():
        profile = run_.profile
        assert profile is not None  # every law saw every used ping
        report.cv[law] = profile.coefficient_of_variation
        report.means[law] = profile.means.tolist()
        report.angle_edges_deg = profile.edges.tolist()
    return report


def evenness_figure(report: EvennessReport) -> Figure:
    """Mean canonical intensity per incidence bin / the law's mean, one line per law."""
    edges = np.asarray(report.angle_edges_deg)
    centres = 0.5 * (edges[:-1] + edges[1:])
    series = []
    for law, listed in report.means.items():
        m = np.asarray(listed, dtype=float)
        series.append(Series(f"{law} (CV {report.cv[law]:.2f})", centres, m / np.nanmean(m),
                             style="o-"))
    return line_figure(series, "Mean canonical intensity per incidence bin (1 = flat)",
                       "incidence angle (deg)", "mean intensity / the law's overall mean",
                       reference=1.0)
