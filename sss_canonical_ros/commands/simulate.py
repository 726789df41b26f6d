"""``sss-canonical simulate -o DIR``: a simulated multi-line survey with its ground truth."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from sss_canonical_ros.commands.progress import progress_bar
from sss_canonical_ros.core.config import FIXED_LAWS
from sss_canonical_ros.render.table import fields
from sss_canonical_ros.sim.options import ALTITUDE_PROFILES, ENCODINGS, SurveyOptions
from sss_canonical_ros.sim.survey import simulate_survey
from sss_canonical_ros.sim.writer import check_output_dir, write_survey

__all__ = ["add_arguments", "no_pairs_warning", "options_from_args", "run"]

_D = SurveyOptions.__dataclass_fields__


def _default(name: str) -> object:
    return _D[name].default


def _altitudes(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError as e:
        raise argparse.ArgumentTypeError(
            f"altitudes are comma-separated metres, got {text!r}"
        ) from e


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``simulate``."""
    parser.add_argument("-o", "--output", required=True, metavar="DIR",
                        help="new (or empty) folder for the survey")
    parser.add_argument("--overwrite", action="store_true",
                        help="write into an existing non-empty folder, replacing its survey files")
    g = parser.add_argument_group("survey")
    g.add_argument("--lines", type=int, default=_default("lines"),
                   help="survey lines (%(default)s)")
    g.add_argument("--pings", type=int, default=_default("pings"),
                   help="pings per line (%(default)s)")
    g.add_argument("--samples", type=int, default=_default("samples"),
                   help="samples per side (%(default)s)")
    g.add_argument("--range", dest="slant_range", type=float, default=_default("slant_range"),
                   help="slant range per side, m (%(default)s)")
    g.add_argument("--line-spacing", type=float, default=_default("line_spacing"),
                   help="across-track distance between lines, m (%(default)s)")
    g.add_argument("--altitudes", type=_altitudes, default=None, metavar="H1,H2,...",
                   help="base altitude of each line, m (default: 6 to 14 m spread over the lines)")
    g.add_argument("--altitude-profile", choices=ALTITUDE_PROFILES,
                   default=_default("altitude_profile"), help="(%(default)s)")
    g.add_argument("--altitude-amplitude", type=float, default=_default("altitude_amplitude"),
                   help="peak deviation of the altitude profile, m (%(default)s)")
    g.add_argument("--ping-spacing", type=float, default=_default("ping_spacing"),
                   help="along-track distance between pings, m (%(default)s)")
    g.add_argument("--blocks", type=int, default=_default("blocks"),
                   help="bright blocks casting shadows (%(default)s)")
    g.add_argument("--seed", type=int, default=_default("seed"), help="(%(default)s)")
    s = parser.add_argument_group("sonar and seafloor")
    s.add_argument("--law", choices=FIXED_LAWS, default=_default("law"),
                   help="Lambertian law of the seafloor (%(default)s)")
    s.add_argument("--beam-width", type=float, default=_default("beam_width_deg"),
                   help="one-way -3 dB vertical beam width, degrees (%(default)s)")
    s.add_argument("--depression", type=float, default=_default("depression_deg"),
                   help="depression of the beam axis, degrees (%(default)s)")
    s.add_argument("--speckle", type=float, default=_default("speckle_looks"), metavar="LOOKS",
                   help="Gamma speckle looks, 0 for none (%(default)s)")
    s.add_argument("--encoding", choices=tuple(ENCODINGS), default=_default("encoding"),
                   help="raw ping encoding (%(default)s)")
    s.add_argument("--ground-resolution", type=float, default=_default("ground_resolution"),
                   help="canonical bin size for params.yaml and the pairs, m (%(default)s)")
    v = parser.add_argument_group("vehicle pose (docs/spec.md section 6.1)")
    v.add_argument("--heading", type=float, default=_default("heading_deg"),
                   help="heading of the lines, degrees clockwise from north (%(default)s)")
    v.add_argument("--roll", type=float, default=_default("roll_amplitude_deg"),
                   metavar="DEG", help="peak roll of a sinusoid, degrees (%(default)s)")
    v.add_argument("--roll-period", type=float, default=_default("roll_period_s"),
                   metavar="S", help="period of the roll, s (%(default)s)")
    v.add_argument("--pitch", type=float, default=_default("pitch_amplitude_deg"),
                   metavar="DEG", help="peak pitch of a sinusoid, degrees (%(default)s)")
    v.add_argument("--pitch-period", type=float, default=_default("pitch_period_s"),
                   metavar="S", help="period of the pitch, s (%(default)s)")
    v.add_argument("--bin-truth", action="store_true",
                   help="also write every canonical bin's world position to truth/line_<i>.npz")
    parser.add_argument("--no-pairs", action="store_true", help="skip the patch pairs")


def options_from_args(args: argparse.Namespace) -> SurveyOptions:
    """SurveyOptions from the parsed command line (SimulationError on a bad value)."""
    return SurveyOptions(
        lines=args.lines, pings=args.pings, samples=args.samples, slant_range=args.slant_range,
        line_spacing=args.line_spacing, altitudes=args.altitudes,
        altitude_profile=args.altitude_profile, altitude_amplitude=args.altitude_amplitude,
        ping_spacing=args.ping_spacing, blocks=args.blocks, seed=args.seed, law=args.law,
        beam_width_deg=args.beam_width, depression_deg=args.depression,
        speckle_looks=args.speckle, encoding=args.encoding,
        ground_resolution=args.ground_resolution, heading_deg=args.heading,
        roll_amplitude_deg=args.roll, roll_period_s=args.roll_period,
        pitch_amplitude_deg=args.pitch, pitch_period_s=args.pitch_period,
    )


def no_pairs_warning(keypoint_sets: int) -> str:
    """The line ``simulate`` writes on stderr when it made no patch pair."""
    return (f"simulate: warning: no patch pairs were made ({keypoint_sets} keypoint sets, none "
            f"with all five windows whole), so `evaluate` has nothing to score: lines that see "
            f"a common seafloor beyond the nadir zone make them, e.g. --lines 3 --pings 800 "
            f"--samples 1024 (or give --no-pairs)")


def run(args: argparse.Namespace) -> int:
    """Simulate, then write the survey folder; prints a one-paragraph summary."""
    options = options_from_args(args)
    out = Path(args.output)
    check_output_dir(out, args.overwrite)  # before the work, not after it
    start = time.perf_counter()
    pings = options.lines * options.pings
    # The forward model, the bags and the pairs each count the survey's pings once.
    stages = 2 if args.no_pairs else 3
    with progress_bar(args, "simulate", stages * pings) as bar:
        survey = simulate_survey(options, progress=bar.advance)
        counts = write_survey(survey, out, overwrite=args.overwrite, pairs=not args.no_pairs,
                              progress=bar.advance, bin_truth=args.bin_truth)
    if not args.no_pairs and not any(counts.values()):
        # The survey is whole (bags, truth), but `evaluate` has nothing to score: say so.
        print(no_pairs_warning(len(survey.keypoint_sets)), file=sys.stderr)
    if not args.quiet:
        pairs = ", ".join(f"{m} {n}" for m, n in counts.items()) or "none"
        print("\n".join(fields([
            ("survey", f"{options.lines} lines x {options.pings} pings x 2x{options.samples} "
             f"samples, seafloor law {options.law}, seed {options.seed}"),
            ("output", str(out)),
            ("truth", f"{len(survey.keypoint_sets)} keypoint sets"),
            ("pairs", pairs),
            ("time", f"{time.perf_counter() - start:.1f} s"),
        ])))
    return 0
