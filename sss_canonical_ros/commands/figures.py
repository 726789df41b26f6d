"""``sss-canonical figures``: the paper's Fig. 5 for a survey, and patch pairs with matches.

``sss-canonical figures INPUT -o OUT [--params FILE.yaml] [-p NAME:=VALUE]`` writes
``OUT/fig5_<input>.png``: raw, beam-corrected, angle-corrected and slant-range-corrected
waterfalls of INPUT (a rosbag2 folder, ``.mcap`` or ``.xtf``, read like ``replay`` reads it).
``--pairs DIR`` (a folder of method folders, as ``simulate`` writes under ``pairs/``, or one
folder of pairs) writes ``OUT/pair_<name>.png`` for ``--pair NAME`` (default: the first name).
The pictures are drawn by :mod:`sss_canonical_ros.evaluation.figures`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sss_canonical_ros.commands.options import add_survey_options, survey_source_from
from sss_canonical_ros.commands.progress import progress_bar
from sss_canonical_ros.core.config import LAMBERTIAN_LAWS
from sss_canonical_ros.errors import EvaluationError
from sss_canonical_ros.evaluation.figures import folder_pair_figure, survey_stage_figure
from sss_canonical_ros.render.plots import save_figure

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``figures``."""
    parser.add_argument("input", nargs="?", metavar="INPUT", type=Path,
                        help="rosbag2 folder, .mcap or .xtf for Fig. 5")
    parser.add_argument("-o", "--output", required=True, metavar="OUT", help="folder for PNGs")
    add_survey_options(parser)
    parser.add_argument("--law", choices=LAMBERTIAN_LAWS,
                        help="Lambertian law of the angle-corrected panel (default: parameters)")
    parser.add_argument("--first-ping", type=int, default=0, help="first ping drawn (%(default)s)")
    parser.add_argument("--max-pings", type=int, default=2000,
                        help="pings drawn at most (%(default)s)")
    parser.add_argument("--pairs", metavar="DIR", help="patch pairs to draw")
    parser.add_argument("--pair", metavar="NAME", help="pair file stem (default: the first)")
    parser.add_argument("--methods", metavar="M1,M2",
                        help="method folders to draw, comma-separated (default: all)")
    parser.add_argument("--scale", type=int, default=1, help="pair picture zoom (%(default)s)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace existing PNGs this package wrote")


def _fig5(args: argparse.Namespace, out: Path) -> Path:
    source = survey_source_from(args)
    with progress_bar(args, "figures") as bar:
        figure = survey_stage_figure(source, args.law, args.first_ping, args.max_pings,
                                     progress=bar.reach)
    name = source.path.name.split(".")[0] or "survey"
    return save_figure(figure, out / f"fig5_{name}.png", overwrite=args.overwrite)


def _pairs(args: argparse.Namespace, out: Path) -> Path:
    methods = args.methods.split(",") if args.methods else None
    figure, name = folder_pair_figure(args.pairs, args.pair, methods, args.scale)
    return save_figure(figure, out / f"pair_{name}.png", overwrite=args.overwrite)


def run(args: argparse.Namespace) -> int:
    """``sss-canonical figures``; returns the exit code."""
    if args.input is None and args.pairs is None:
        raise EvaluationError("nothing to draw: give INPUT (for Fig. 5) and/or --pairs DIR")
    out = Path(args.output)
    written = []
    if args.input is not None:
        written.append(_fig5(args, out))
    if args.pairs is not None:
        written.append(_pairs(args, out))
    for path in written:
        if not args.quiet:
            print(f"wrote {path}")
    return 0
