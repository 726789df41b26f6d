"""Real sonars: the sonar altitude and the default law's evenness on files with other sonars'
traits, and on the repository's own XTF (docs/real-sonars.md shows what this prints).

    .venv/bin/python benchmarks/bench_real_sonars.py [--figures docs/img] [--pings N]

The surveys are built as the tests build them (sim.traits, io.xtf_writer), from the
repository's real Marine Sonic pings (true altitude: the recorded one) and from the simulator
(true altitude: the simulation's):

- ``marine-sonic``: the repository's XTF as it is (beam-edge first return);
- ``nadir-1byte``: a wide beam (header tilt 30, width 90) that sees nadir, a specular spike at
  exactly h, 1-byte samples, an extra bathymetry channel;
- ``towed-target``: 512 samples of 1 byte, no altitude recorded, a long bright target in the
  water column on the port side for pings 100-300;
- ``towed-school``: the same with the target on both sides (a school under the towfish);
- ``sim-nadir``: the simulator's wide beam with a specular nadir, no altitude recorded;
- ``sim-calibrated``: the simulator's 60 / 30 deg beam, whose first return fits neither model:
  the altitude topic serves the first half, then drops out; the sonar fills in, calibrated.

It prints the sonar altitude against the truth with the default parameters (median and 95th
percentile of |sonar - true|, the share of pings jumping > 0.5 m, the first-return model the
data chose), the evenness (CV) of every law with no parameters, and the estimator's cost per
ping against the canonical transform's in the same process (medians; the machine is shared,
so read the ratio, not the milliseconds).
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from harness import median_time  # noqa: E402

from sss_canonical_ros.core import CanonicalConfig, CanonicalTransform  # noqa: E402
from sss_canonical_ros.core.altitude import AltitudeLookup  # noqa: E402
from sss_canonical_ros.core.bottom import SonarAltitudeEstimator, side_returns  # noqa: E402
from sss_canonical_ros.core.pipeline import PingPipeline  # noqa: E402
from sss_canonical_ros.core.transform import display_to_sides  # noqa: E402
from sss_canonical_ros.evaluation.evenness import LAWS, measure_evenness  # noqa: E402
from sss_canonical_ros.io.survey import Survey, SurveySource  # noqa: E402
from sss_canonical_ros.io.xtf import ChannelKind, read_xtf  # noqa: E402
from sss_canonical_ros.io.xtf_writer import write_survey_xtf  # noqa: E402
from sss_canonical_ros.render.table import table  # noqa: E402
from sss_canonical_ros.sim import SurveyOptions, simulate_survey, traits  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
XTF = ROOT / "test" / "data" / "xtf" / "scotsman-iver2.xtf"


def build(out: Path) -> dict[str, tuple[Path, np.ndarray]]:
    """The surveys and their true altitudes."""
    pings = [p for p in read_xtf(XTF) if math.isfinite(p.altitude)]
    rows = np.stack([p.row for p in pings]).astype(np.float64)
    h = np.array([p.altitude for p in pings])
    dr, sr = pings[0].slant_resolution, pings[0].slant_range
    common = dict(stamps=np.array([p.stamp for p in pings]),
                  pitch=np.array([p.pitch for p in pings]))
    files = {}
    files["nadir-1byte"] = out / "nadir.xtf"
    write_survey_xtf(files["nadir-1byte"], traits.quantise(traits.nadir_echo(rows, h, dr), "u1"),
                     sr, altitudes=h, tilt_deg=30.0, beam_width_deg=90.0,
                     extra=[ChannelKind.BATHYMETRY], **common)
    towed = traits.downsample(rows, 2)
    port = traits.water_column_target(towed, h, 2 * dr, slice(100, 300))
    files["towed-target"] = out / "towed.xtf"
    write_survey_xtf(files["towed-target"], traits.quantise(port, "u1"), sr, **common)
    school = traits.water_column_target(port, h, 2 * dr, slice(100, 300), side=1, seed=5)
    files["towed-school"] = out / "school.xtf"
    write_survey_xtf(files["towed-school"], traits.quantise(school, "u1"), sr, **common)
    o = SurveyOptions(lines=1, pings=400, samples=800, slant_range=40.0, blocks=12,
                      altitudes=(7.0,), beam_width_deg=90.0, depression_deg=30.0, seed=4)
    line = simulate_survey(o).lines[0]
    sim = traits.nadir_echo(line.raw.astype(np.float64), line.altitudes, o.slant_resolution)
    files["sim-nadir"] = out / "sim.xtf"
    write_survey_xtf(files["sim-nadir"], traits.quantise(sim, "u1"), o.slant_range,
                     tilt_deg=30.0, beam_width_deg=90.0)
    result = {"marine-sonic": (XTF, np.array([p.altitude for p in read_xtf(XTF)]))}
    for name, path in files.items():
        result[name] = (path, line.altitudes if name.startswith("sim") else h)
    return result


def sonar_trace(path: Path) -> tuple[np.ndarray, np.ndarray, str]:
    """The sonar's altitude per ping (defaults, altitude_source sonar), the port side's raw
    first return (m, whatever it is), and the model the data chose."""
    est, first, kind = [], [], ""
    with Survey(SurveySource(path, {"altitude_source": "sonar"})) as survey:
        for p in survey:
            if p.sonar is None:
                continue
            est.append(p.sonar.altitude)
            config = survey.pipeline.config_for(float(p.slant_resolution))
            port = side_returns(display_to_sides(p.row[np.newaxis])[0], config)[0]
            first.append(port[0].slant_range if port else math.nan)
            kind = str(p.sonar.kind)
    return np.array(est), np.array(first), kind


def altitude_row(name: str, est: np.ndarray, truth: np.ndarray, kind: str) -> list[str]:
    err = est - truth
    a = np.abs(err[np.isfinite(err)])
    h = float(np.nanmedian(truth))
    jumps = float(np.mean(np.abs(np.diff(est)) > 0.5)) * 100
    return [name, f"{np.isfinite(est).sum()}/{est.size}", f"{h:.2f}", f"{np.median(a):.3f}",
            f"{100 * np.median(a) / h:.1f}", f"{np.percentile(a, 95):.3f}", f"{jumps:.1f}", kind]


def calibrated() -> list[str]:
    """The simulator's 60 / 30 deg beam: the topic for the first half, then the sonar."""
    o = SurveyOptions(lines=1, pings=400, samples=800, slant_range=40.0, blocks=12,
                      altitudes=(7.0,), seed=5)
    line = simulate_survey(o).lines[0]
    h = line.altitudes
    out = {}
    for calibrate in (True, False):
        pipe = PingPipeline({"slant_resolution": o.slant_resolution,
                             "altitude_source": "topic_then_sonar",
                             "sonar_calibration": calibrate})
        alts = []
        for i, row in enumerate(line.raw):
            topic = (AltitudeLookup(float(h[i]), "ok", 0.0) if i < 200
                     else AltitudeLookup(math.nan, "no_altitude", math.nan))
            alts.append(pipe.decide(row, topic).altitude)
        out[calibrate] = (np.array(alts[200:]), str(pipe.sonar_estimator(o.slant_resolution).kind))
    rows = []
    for calibrate, (alts, kind) in out.items():
        label = "sim-calibrated" if calibrate else "sim-uncalibrated"
        rows.append(altitude_row(label, alts, h[200:], kind))
    return rows


def timing(path: Path) -> tuple[float, float]:
    pings = [p for p in read_xtf(path) if p.ok]
    rows = np.stack([p.row for p in pings])
    alts = np.array([p.altitude if math.isfinite(p.altitude) else 5.0 for p in pings])
    cfg = CanonicalConfig(slant_resolution=pings[0].slant_resolution, ground_resolution=0.05)

    def sonar() -> None:
        est = SonarAltitudeEstimator(cfg)
        for row, p in zip(rows, pings, strict=True):
            est(row, p.pitch)

    def transform() -> None:
        t = CanonicalTransform(cfg)
        for row, a in zip(rows, alts, strict=True):
            t(row, a)

    n = len(pings)
    return median_time(sonar, 3) / n, median_time(transform, 3) / n


def figures(surveys: dict, traces: dict, evenness: dict, out: Path) -> list[Path]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    written = []

    def save(fig: Figure, name: str) -> None:
        FigureCanvasAgg(fig)
        path = out / name
        fig.savefig(path, dpi=110)
        written.append(path)

    # 1. The two kinds of first return: median raw profile against r / h.
    fig = Figure(figsize=(8, 3.4), layout="constrained")
    ax = fig.add_subplot()
    bins = np.arange(0.5, 2.5, 0.02)
    for name, colour, style in (("nadir-1byte", "tab:red", "-"),
                                ("marine-sonic", "tab:blue", "--")):
        path, truth = surveys[name]
        pings = [p for p in read_xtf(path) if p.ok]
        profiles = []
        for p, h in zip(pings, truth, strict=True):
            if not math.isfinite(h):
                continue
            n = p.n_samples
            x = p.row[n:].astype(float)  # starboard, near to far
            q = (np.arange(n) + 0.5) * p.slant_resolution / h
            k = np.digitize(q, bins)
            sums = np.bincount(k, weights=x, minlength=bins.size + 1)
            counts = np.bincount(k, minlength=bins.size + 1)
            with np.errstate(invalid="ignore"):
                profiles.append(sums[1:bins.size] / counts[1:bins.size])
        m = np.nanmedian(np.array(profiles), axis=0)
        far = np.nanmedian(m[(bins[:-1] > 1.6) & (bins[:-1] < 2.2)])
        ax.plot(bins[:-1], m / far, color=colour, ls=style, lw=2,
                label=f"{name} ({traces[name][2]})")
    ax.axvline(1.0, color="grey", lw=0.8, ls="--")
    ax.axvline(1 / math.sin(math.radians(60)), color="grey", lw=0.8, ls=":")
    ax.set_xlabel("slant range / recorded altitude")
    ax.set_ylabel("median echo / far-range level")
    ax.set_title("Two kinds of first return: a ramp from the beam's edge, a spike at nadir")
    ax.legend()
    save(fig, "real_sonars_first_return.png")

    # 2. The school under the towfish: the raw first return, the track, the truth.
    fig = Figure(figsize=(8, 3.4), layout="constrained")
    ax = fig.add_subplot()
    est, first, _ = traces["towed-school"]
    truth = surveys["towed-school"][1]
    pings = np.arange(est.size)
    ax.plot(pings, first * math.sin(math.radians(60)), ".", ms=2, color="tab:orange",
            label="port's raw first return x sin 60 deg (the school: pings 100-300)")
    ax.plot(pings, truth, color="black", lw=2.5, label="true altitude")
    ax.plot(pings, est, color="tab:red", lw=1.2, label="sonar altitude (default)")
    ax.set_xlabel("ping")
    ax.set_ylabel("altitude (m)")
    ax.set_title("A water-column target on both sides is not taken for the floor")
    ax.legend(fontsize=8)
    save(fig, "real_sonars_altitude.png")

    # 3. Evenness on the repository file: every law, the default highlighted.
    fig = Figure(figsize=(8, 3.4), layout="constrained")
    ax = fig.add_subplot()
    report = evenness["marine-sonic"]
    edges = np.asarray(report.angle_edges_deg)
    centres = 0.5 * (edges[:-1] + edges[1:])
    for law in LAWS:
        m = np.asarray(report.means[law], dtype=float)
        ax.plot(centres, m / np.nanmean(m), lw=3 if law == report.default_law else 1.2,
                label=f"{law} (CV {report.cv[law]:.2f})"
                + (" default" if law == report.default_law else ""))
    ax.set_xlabel("incidence angle (deg)")
    ax.set_ylabel("mean / the law's mean")
    ax.set_title("Evenness across incidence, Marine Sonic file, no parameters")
    ax.legend(fontsize=8)
    save(fig, "real_sonars_evenness.png")
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--figures", type=Path, help="write the three figures into DIR")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        surveys = build(Path(tmp))
        traces = {name: sonar_trace(path) for name, (path, _) in surveys.items()}
        rows = [altitude_row(name, est, surveys[name][1], kind)
                for name, (est, _, kind) in traces.items()]
        rows += calibrated()
        print("Sonar altitude against the true altitude, default parameters "
              "(altitude_source sonar; sim-calibrated: topic_then_sonar, the topic gone after "
              "half the pings, rows are that second half):")
        print(table(["survey", "estimates", "median h m", "median |err| m", "% of h",
                     "p95 |err| m", "% jumps > 0.5 m", "model"], rows))
        evenness = {name: measure_evenness(path) for name, (path, _) in surveys.items()}
        print()
        print("Evenness (CV of the mean per 5 deg incidence bin, 0 = flat), no parameters:")
        print(table(["survey", *LAWS, "default"],
                    [[name, *(f"{r.cv[law]:.3f}" for law in LAWS), r.default_law]
                     for name, r in evenness.items()]))
        sonar, transform = timing(XTF)
        print()
        print("Cost per ping on the repository file (median of 3 runs, same process; machine "
              "shared with other work):")
        print(table(["sonar altitude ms", "canonical transform ms", "ratio"],
                    [[f"{sonar * 1e3:.3f}", f"{transform * 1e3:.3f}",
                      f"{sonar / transform:.2f}"]]))
        if args.figures is not None:
            for path in figures(surveys, traces, evenness, args.figures):
                print(f"wrote {path}")
        print(f"({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
