"""``make demo``: the package's main jobs, end to end, on built-in simulated sample data.

1. Simulates a three-line survey with ground truth (``sss-canonical simulate``'s code) into
   ``OUT/sample``: MCAP bags with ``/sss/raw`` and ``/altitude``, the parameter file, patch pairs.
2. Canonicalises line 0 with every law and writes raw and canonical waterfalls as PNGs.
3. Starts the live node ``sss_canonical_node`` in its own process, plays line 0 into it over
   DDS (loopback only), records what it publishes and writes the waterfall it published.
4. Replays the line-0 bag offline (``sss-canonical replay``) into a canonical bag, PNG and NPZ.
5. Scores the patch pairs (``sss-canonical evaluate``): raw against every law, as the paper does.

Everything goes under ``OUT`` (default ``out/``). The demo marks the folder it creates with
:data:`DEMO_MARKER` and rewrites it on the next run; it never deletes a folder without that mark
(one the user made, or holding their files): it refuses with the reason instead. An empty
folder is used as it is.

    python -m sss_canonical_ros.demo.make [--out out] [--quick]
"""

from __future__ import annotations

import argparse
import os
import random
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from sss_canonical_ros.commands.main import main as cli_main
from sss_canonical_ros.core import CanonicalTransform
from sss_canonical_ros.demo.live import run_live_demo
from sss_canonical_ros.render.mono8 import to_mono8, write_png
from sss_canonical_ros.render.plots import canonical_panel, raw_panel, save_figure, waterfall_figure
from sss_canonical_ros.sim import SurveyOptions, canonical_config, simulate_survey, write_survey
from sss_canonical_ros.sim.writer import survey_parameters

# Before rclpy is first imported (demo/live.py imports it when the node step runs).
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(1, 100)))

__all__ = ["DEMO_MARKER", "main", "prepare_out"]

#: Written into the folder the demo creates; only a folder holding it is ever deleted.
DEMO_MARKER = ".sss_canonical_demo"

_LAWS = ("none", "cos", "cos2", "cot", "adaptive")


def _say(text: str) -> None:
    print(text, flush=True)


def _waterfalls(survey, out: Path) -> list[Path]:
    """Raw and canonical waterfalls of line 0 as plain mono8 PNGs (one pixel per ping and
    column), and ``overview.png``: raw and cos2 as a figure with axes in metres."""
    line = survey.lines[0]
    written = [write_png(out / "waterfall_raw.png", to_mono8(line.raw), overwrite=True)]
    rows = {}
    for law in _LAWS:
        config = canonical_config(survey.options, law)
        rows[law] = CanonicalTransform(config)(line.raw, line.altitudes)
        written.append(
            write_png(out / f"waterfall_canonical_{law}.png", to_mono8(rows[law]), overwrite=True)
        )
    config = canonical_config(survey.options, "cos2")
    figure = waterfall_figure(
        [raw_panel("raw (slant range)", line.raw,
                   config.slant_resolution, config.first_sample_range),
         canonical_panel("canonical, cos2 (ground range)", rows["cos2"],
                         config.ground_resolution)],
        title="A simulated survey line (make demo)")
    written.append(save_figure(figure, out / "overview.png", overwrite=True))
    return written


def _cli(*argv: str) -> int:
    code = cli_main(list(argv))
    if code:
        raise SystemExit(f"demo: sss-canonical {argv[0]} failed with exit code {code}")
    return code


def prepare_out(out: Path) -> None:
    """An empty ``out`` marked as the demo's: a folder the demo made before is removed first;
    anything else that exists raises SystemExit with the reason (nothing is deleted)."""
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise SystemExit(f"demo: {out} exists and is not a folder; choose another --out")
    if out.is_dir() and any(out.iterdir()):
        if not (out / DEMO_MARKER).is_file():
            raise SystemExit(
                f"demo: {out} exists and was not made by the demo (no {DEMO_MARKER} in it); "
                f"refusing to delete it: choose another --out, or remove it yourself"
            )
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / DEMO_MARKER).write_text("made by python -m sss_canonical_ros.demo; rewritten by "
                                   "the next run\n")


def _live(survey, out: Path, quick: bool) -> None:
    """Step 3: line 0 played into the live node over DDS; SystemExit if it lost pings."""
    line = survey.lines[0]
    rate = 50.0
    n_live = min(line.raw.shape[0], 400 if not quick else 200)
    params = {k: v for k, v in survey_parameters(survey).items()
              if k in ("slant_resolution", "ground_resolution", "max_ground_range",
                       "lambertian_law", "beam_width_deg", "depression_deg",
                       "nadir_angle_deg")}
    _say(f"[3/5] live node: {n_live} pings of line 0 at {rate:g} Hz over DDS (loopback, "
         f"domain {os.environ['ROS_DOMAIN_ID']})")
    live = run_live_demo(line.raw[:n_live], line.altitudes[:n_live], rate, params, out)
    _say(f"      sent {live['pings_sent']}, canonical received {live['canonical_received']}, "
         f"waterfalls {live['waterfalls_received']}, node exit code {live['exit_code']}")
    _say(f"      latency ping stamp -> canonical received: p50 {live['latency_p50_ms']:.2f} "
         f"ms, p99 {live['latency_p99_ms']:.2f} ms, max {live['latency_max_ms']:.2f} ms")
    if live["png"]:
        _say(f"      -> {live['png']}")
    if live["exit_code"] != 0 or live["canonical_received"] < live["pings_sent"]:
        raise SystemExit("demo: the live node lost pings or did not stop cleanly")


def _offline(sample: Path, out: Path) -> None:
    """Steps 4 and 5: the line-0 bag replayed, the patch pairs scored (the command line)."""
    _say("[4/5] offline replay of the line-0 bag")
    _cli("replay", str(sample / "bags" / "line_0"), "-o", str(out / "replay_line_0"),
         "--params", str(sample / "params.yaml"), "--png", str(out / "replay_line_0.png"),
         "--npz", str(out / "replay_line_0.npz"), "--waterfall", "--quiet")
    data = np.load(out / "replay_line_0.npz")
    _say(f"      -> {out / 'replay_line_0'} (bag: /sss/canonical, /sss/waterfall)")
    _say(f"      -> {out / 'replay_line_0.png'}")
    _say(f"      -> {out / 'replay_line_0.npz'} (canonical {data['canonical'].shape} float32, "
         f"stamps, ground-range grid)")

    _say("[5/5] patch-pair evaluation: raw against each law (the paper's Tables I-III)")
    _cli("evaluate", str(sample / "pairs"), "--json", str(out / "evaluation.json"))
    _say(f"      -> {out / 'evaluation.json'}")


def main(argv: list[str] | None = None) -> int:
    """Run the demo; returns the exit code."""
    ap = argparse.ArgumentParser(prog="python -m sss_canonical_ros.demo.make", description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("out"), help="output folder (rewritten)")
    ap.add_argument("--quick", action="store_true", help="a smaller survey, for a smoke run")
    ap.add_argument("--no-node", action="store_true", help="skip the live-node step")
    args = ap.parse_args(argv)
    out: Path = args.out
    start = time.monotonic()
    prepare_out(out)

    pings = 300 if args.quick else 800
    options = SurveyOptions(lines=2 if args.quick else 3, pings=pings, samples=1024, seed=7)
    _say(f"[1/5] simulating {options.lines} survey lines of {pings} pings, 2x{options.samples} "
         f"samples, {options.slant_range:g} m range, seafloor law {options.law}")
    survey = simulate_survey(options)
    sample = out / "sample"
    write_survey(survey, sample)
    _say(f"      -> {sample} (bags/line_*, params.yaml, reflectivity map, ground truth, pairs/)")

    _say("[2/5] canonical waterfalls of line 0, every law")
    for path in _waterfalls(survey, out):
        _say(f"      -> {path}")

    if args.no_node:
        _say("[3/5] live node: skipped (--no-node)")
    else:
        _live(survey, out, args.quick)
    _offline(sample, out)
    _say(f"\ndemo done in {time.monotonic() - start:.0f} s; everything is under {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
