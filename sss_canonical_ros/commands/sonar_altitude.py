"""``sss-canonical sonar-altitude``: the altitude from each ping's first seafloor return,
against the recorded altitude.

The command line of :func:`sss_canonical_ros.evaluation.altitude.trace_altitude`: a summary
on stdout; ``--csv`` one line per ping; ``--png`` both traces over ping number; ``--json`` the
summary numbers.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sss_canonical_ros.commands.options import add_survey_options, survey_source_from
from sss_canonical_ros.commands.progress import progress_bar
from sss_canonical_ros.evaluation.altitude import (
    ALTITUDE_CSV,
    ALTITUDE_JSON,
    trace_altitude,
    trace_figure,
)
from sss_canonical_ros.files import PNG, check_output
from sss_canonical_ros.render.plots import save_figure

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``sss-canonical sonar-altitude``."""
    parser.description = (
        "Altitude from each ping's first seafloor return (both sides, smoothed, outliers "
        "rejected), compared with the recorded altitude."
    )
    parser.add_argument("input", metavar="BAG_OR_XTF", type=Path,
                        help="rosbag2 folder, .mcap or .xtf file (read only)")
    add_survey_options(parser)
    parser.add_argument("--csv", metavar="FILE", type=Path, help="one line per ping")
    parser.add_argument("--png", metavar="FILE", type=Path, help="plot both traces")
    parser.add_argument("--json", metavar="FILE", type=Path, help="the summary numbers")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace existing outputs this package wrote")


def run(args: argparse.Namespace) -> int:
    """``sss-canonical sonar-altitude``; returns the exit code."""
    for path, fmt in ((args.csv, ALTITUDE_CSV), (args.png, PNG), (args.json, ALTITUDE_JSON)):
        if path is not None:
            check_output(path, args.overwrite, fmt)  # before the survey is read
    source = survey_source_from(args)
    with progress_bar(args, "sonar-altitude") as bar:
        trace = trace_altitude(source, progress=bar.reach)
    if not args.quiet:
        print("\n".join(trace.lines()))
    if args.csv is not None:
        trace.write_csv(args.csv, overwrite=args.overwrite)
    if args.png is not None:
        save_figure(trace_figure(trace), args.png, overwrite=args.overwrite)
    if args.json is not None:
        trace.write_json(args.json, overwrite=args.overwrite)
    return 0
