"""The altitude from each ping's first seafloor return, against the recorded altitude
(``sss-canonical sonar-altitude``).

Every ping of the survey goes through :class:`~sss_canonical_ros.core.SonarAltitudeEstimator`
in order (those without a recorded altitude too: that is where the estimate is needed). Where
the survey records an altitude, the estimate is compared with it: median absolute error, 95th
percentile, bias. For ``.xtf`` input the vehicle's pitch (``SensorPitch``) is used, which tilts
the sidescan fan and lengthens the first return by ``1 / cos(pitch)``; bags carry no attitude
and are taken as level.

:func:`trace_altitude` gives an :class:`AltitudeTrace`: its summary (printed, and
:meth:`~AltitudeTrace.write_json`), one CSV line per ping (:meth:`~AltitudeTrace.write_csv`)
and :func:`trace_figure`, both traces over ping number.
"""

from __future__ import annotations

import csv
import json
import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from sss_canonical_ros.core.enums import AltitudeSource
from sss_canonical_ros.errors import SssCanonicalError
from sss_canonical_ros.files import FileFormat, FileKind, write_whole
from sss_canonical_ros.io.survey import Survey, SurveySource
from sss_canonical_ros.render.plots import Series, line_figure
from sss_canonical_ros.render.table import fields, table

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["ALTITUDE_CSV", "ALTITUDE_JSON", "AltitudeTrace", "trace_altitude", "trace_figure"]

#: The columns of ``--csv``, one line per ping.
CSV_COLUMNS = ("ping", "recorded_m", "estimate_m", "reason", "first_return_port_m",
               "first_return_starboard_m", "pitch_deg")
#: ``--csv`` and ``--json``, as ``--overwrite`` knows those this package wrote.
ALTITUDE_CSV = FileFormat(FileKind.CSV, CSV_COLUMNS, "sonar-altitude CSV")
ALTITUDE_JSON = FileFormat(FileKind.JSON, ("source", "pings", "estimates", "compared"),
                           "sonar-altitude JSON")


@dataclass
class AltitudeTrace:
    """Per ping: recorded and estimated altitude (m, NaN where none), reason, first returns."""

    source: str
    recorded: list[float] = field(default_factory=list)
    estimate: list[float] = field(default_factory=list)
    reason: list[str] = field(default_factory=list)
    first_port: list[float] = field(default_factory=list)
    first_starboard: list[float] = field(default_factory=list)
    pitch_deg: list[float] = field(default_factory=list)
    used_pitch: bool = False
    model: str = ""  # the first-return model the data chose (core.bottom FirstReturnKind)
    parameters: str = ""  # the beam geometry in use and where it came from

    def errors(self) -> np.ndarray:
        """Estimate - recorded over the pings that have both, m."""
        rec, est = np.asarray(self.recorded), np.asarray(self.estimate)
        both = np.isfinite(rec) & np.isfinite(est)
        return est[both] - rec[both]

    def summary(self) -> dict[str, object]:
        """The numbers of the summary line(s), JSON-ready."""
        err = self.errors()
        rec = np.asarray(self.recorded)
        out: dict[str, object] = {
            "source": self.source,
            "pings": len(self.estimate),
            "estimates": int(np.isfinite(self.estimate).sum()),
            "reasons": dict(Counter(self.reason)),
            "pitch": "from the file (SensorPitch)" if self.used_pitch else "not known: level",
            "model": self.model, "parameters": self.parameters,
            "compared": int(err.size),
            "recorded_without_estimate": int((np.isfinite(rec)
                                              & ~np.isfinite(self.estimate)).sum()),
        }
        if err.size:
            a = np.abs(err)
            out.update(median_abs_error_m=float(np.median(a)), p95_abs_error_m=float(
                np.percentile(a, 95)), max_abs_error_m=float(a.max()),
                median_error_m=float(np.median(err)))
        return out

    def lines(self) -> list[str]:
        """The summary printed by the command: the run, then the errors as a table."""
        s = self.summary()
        reasons = ", ".join(f"{k} {v}" for k, v in Counter(self.reason).items())
        out = fields([
            ("input", s["source"]),
            ("pings", f"{s['pings']}, {s['estimates']} with an estimate ({reasons})"),
            ("pitch", s["pitch"]),
            *([("model", f"{self.model} first return (beam_edge: h = r sin(edge) cos(pitch); "
                         "nadir: h = r; docs/real-sonars.md)")] if self.model else []),
            *([("params", self.parameters)] if self.parameters else []),
            ("compared", f"{s['compared']} pings with both a recorded altitude and an estimate"),
        ])
        if not s["compared"]:
            return [*out, "no recorded altitude to compare with"]
        rows = [
            ["median |error|", f"{s['median_abs_error_m']:.3f}"],
            ["95th percentile |error|", f"{s['p95_abs_error_m']:.3f}"],
            ["max |error|", f"{s['max_abs_error_m']:.3f}"],
            ["median error (bias)", f"{s['median_error_m']:+.3f}"],
        ]
        return [*out, "", table(["sonar - recorded altitude", "m"], rows)]

    def write_csv(self, path: str | Path, overwrite: bool = False) -> Path:
        """One line per ping (:data:`CSV_COLUMNS`, 4 decimals, empty where NaN), whole."""
        def write(f: IO[Any]) -> None:
            w = csv.writer(f)
            w.writerow(CSV_COLUMNS)
            for i, row in enumerate(zip(self.recorded, self.estimate, self.reason,
                                        self.first_port, self.first_starboard,
                                        self.pitch_deg, strict=True)):
                w.writerow([i, *(f"{v:.4f}" if isinstance(v, float) and math.isfinite(v)
                                 else ("" if isinstance(v, float) else v) for v in row)])

        return write_whole(path, write, ALTITUDE_CSV, overwrite, text=True)

    def write_json(self, path: str | Path, overwrite: bool = False) -> Path:
        """:meth:`summary` as ``path`` (indented), written whole."""
        text = json.dumps(self.summary(), indent=2) + "\n"
        return write_whole(path, lambda f: f.write(text), ALTITUDE_JSON, overwrite, text=True)


def trace_altitude(
    source: SurveySource | str | Path,
    progress: Callable[[int, int | None], None] | None = None,
) -> AltitudeTrace:
    """The sonar's altitude at every ping of ``source`` beside the recorded one.

    The pings go through the survey's pipeline (core.pipeline) with ``altitude_source`` sonar,
    so each estimate is the one replay and the node would use, with the pitch where the input
    records it; the recorded altitude is the topic's association at the ping's stamp.
    ``progress(pings read, pings in the survey or None)`` is called as the pings are read.
    """
    source = SurveySource.of(source).with_params(
        {"altitude_source": AltitudeSource.SONAR.value})
    path = source.path
    trace = AltitudeTrace(source=str(path), used_pitch=False)
    with Survey(source, progress=progress) as survey:
        trace.used_pitch = survey.is_xtf  # told by the content (io.formats)
        for p in survey:
            if p.sonar is None:  # a message that is no ping
                continue
            trace.recorded.append(float(p.topic_altitude))
            trace.estimate.append(p.sonar.altitude)
            trace.reason.append(p.sonar.reason)
            trace.first_port.append(p.sonar.first_return[0])
            trace.first_starboard.append(p.sonar.first_return[1])
            trace.pitch_deg.append(p.pitch)
            trace.model = str(p.sonar.kind)
        line = survey.parameter_line()  # the geometry, and where from (XTF header, metadata)
        trace.parameters = ", ".join(part for part in line.split(", ")
                                     if part.startswith(("depression_deg", "beam_width_deg")))
    if not trace.estimate:
        raise SssCanonicalError(f"{path} holds no ping")
    return trace


def trace_figure(trace: AltitudeTrace) -> Figure:
    """Recorded and sonar altitude over ping number."""
    s = trace.summary()
    pings = np.arange(len(trace.estimate), dtype=float)
    title = "Altitude: recorded, and from the sonar's first seafloor return"
    if s["compared"]:
        title += (f"\nmedian |error| {s['median_abs_error_m']:.2f} m, "
                  f"95th percentile {s['p95_abs_error_m']:.2f} m")
    series = [
        Series("recorded", pings, np.asarray(trace.recorded), "0.2", width=2.5),
        Series("sonar estimate", pings, np.asarray(trace.estimate), "tab:red", width=1.2),
    ]
    return line_figure(series, title, "ping", "altitude (m)", size=(9.0, 3.8))
