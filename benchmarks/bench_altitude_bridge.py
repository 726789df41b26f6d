"""The sonar's altitude over failed first-return picks: pings written and their error, before
and after bridging (core/altitude_bridge.py; docs/real-sonars.md shows what this prints).

    .venv/bin/python benchmarks/bench_altitude_bridge.py [--repeats 5]

Surveys, each read with ``altitude_source: sonar`` and compared with the true altitude:

- ``seabat-sim``: ``sim.traits.seabat_survey()``, a simulated SeaBat-type line of 1,033 pings
  (a 90 deg beam at 30 deg that sees nadir, a sharp specular echo at h, a wreck 2.5 m tall
  under the track, a school over both sides and a fish crossing the first return, runs of 1
  to 15 pings of aerated water where the pick fails); true altitude: the simulation's;
- ``scotsman-iver2``: the repository's real Marine Sonic XTF; true altitude: its recorded
  ``SensorPrimaryAltitude`` (a sample-and-hold, so part of the error is the recording's).

Rules: ``before`` is ``sonar_bridge_time: 0`` (the estimator alone: its pick, else its hold for
5 pings, else the ping is skipped), ``offline`` the replay's forward-backward bridge (the
default, 2 s), ``live`` the node's prediction from the picks before the gap (the pipeline of a
live node, fed ping by ping). Then the cost: a survey read with and without the bridge
(medians of ``--repeats`` runs, same process; the machine is shared, read the ratio).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from harness import median_time  # noqa: E402

from sss_canonical_ros.core.altitude import AltitudeLookup  # noqa: E402
from sss_canonical_ros.core.pipeline import PingPipeline  # noqa: E402
from sss_canonical_ros.io.survey import Survey, SurveySource, ns_to_seconds  # noqa: E402
from sss_canonical_ros.io.xtf import read_xtf  # noqa: E402
from sss_canonical_ros.io.xtf_writer import write_survey_xtf  # noqa: E402
from sss_canonical_ros.render.table import table  # noqa: E402
from sss_canonical_ros.sim import traits  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
XTF = ROOT / "test" / "data" / "xtf" / "scotsman-iver2.xtf"


def surveys(out: Path) -> dict[str, tuple[Path, np.ndarray]]:
    """``name -> (file, true altitude per ping)``."""
    s = traits.seabat_survey()
    path = out / "seabat.xtf"
    write_survey_xtf(path, s.rows, s.slant_range, altitudes=s.altitudes, stamps=s.stamps,
                     tilt_deg=30.0, beam_width_deg=90.0)
    recorded = np.array([p.altitude for p in read_xtf(XTF)])
    return {"seabat-sim": (path, s.altitudes), "scotsman-iver2": (XTF, recorded)}


def offline(path: Path, bridge_time: float) -> tuple[np.ndarray, int]:
    """Altitude per ping as replay reads it (NaN: skipped), and how many were bridged."""
    alt, bridged = [], 0
    params = {"altitude_source": "sonar", "sonar_bridge_time": bridge_time}
    with Survey(SurveySource(path, params)) as survey:
        for p in survey:
            alt.append(p.altitude if p.ok else math.nan)
            bridged += p.altitude_bridged
    return np.array(alt), bridged


def live(path: Path) -> tuple[np.ndarray, int]:
    """Altitude per ping as the node decides it (its live pipeline, ping by ping)."""
    pipe = PingPipeline({"altitude_source": "sonar"}, live=True)
    alt, bridged = [], 0
    none = AltitudeLookup(math.nan, "no_altitude", math.nan)
    for p in read_xtf(path):
        d = pipe.decide(p.row, none, slant_resolution=p.slant_resolution, pitch_deg=p.pitch,
                        stamp=ns_to_seconds(p.stamp_ns))
        alt.append(d.altitude if d.ok else math.nan)
        bridged += d.bridged
    return np.array(alt), bridged


def row(name: str, rule: str, alt: np.ndarray, truth: np.ndarray, bridged: int) -> list[str]:
    ok = np.isfinite(alt) & np.isfinite(truth)
    written = np.isfinite(alt)
    err = np.abs(alt[ok] - truth[ok])
    rel = err / truth[ok]
    return [name, rule, f"{written.sum()}/{alt.size}", f"{100 * written.mean():.1f}",
            str(bridged), f"{np.median(err):.3f}", f"{100 * np.median(rel):.2f}",
            f"{np.percentile(err, 95):.3f}", f"{err.max():.2f}"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per variant")
    args = ap.parse_args(argv)
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    with tempfile.TemporaryDirectory() as tmp:
        files = surveys(Path(tmp))
        rows = []
        for name, (path, truth) in files.items():
            for rule, (alt, bridged) in (("before", offline(path, 0.0)),
                                         ("offline", offline(path, 2.0)),
                                         ("live", live(path))):
                rows.append(row(name, rule, alt, truth, bridged))
        print(table(["survey", "rule", "written", "%", "bridged", "median |err| m",
                     "% of h", "p95 |err| m", "max m"], rows))
        path = files["seabat-sim"][0]
        t0 = time.perf_counter()
        runs: dict[float, list[float]] = {0.0: [], 2.0: []}
        for _ in range(args.repeats):  # interleaved: a shared machine's load hits both alike
            for bridge_time, times in runs.items():
                times.append(median_time(lambda b=bridge_time: offline(path, b), 1))
        base, with_bridge = (statistics.median(runs[b]) for b in (0.0, 2.0))
        n = files["seabat-sim"][1].size
        print(f"\nreading seabat-sim ({n} pings, altitude_source sonar), median of "
              f"{args.repeats}: without the bridge {1e3 * base / n:.3f} ms/ping, with it "
              f"{1e3 * with_bridge / n:.3f} ms/ping (x{with_bridge / base:.3f}); "
              f"{time.perf_counter() - t0:.0f} s")
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
