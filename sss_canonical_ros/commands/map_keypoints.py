"""``sss-canonical map-keypoints``: annotations (ping, column) between raw and canonical columns.

The command line of :func:`sss_canonical_ros.evaluation.keypoints.map_keypoints` (the CSV
formats are described there): each annotation mapped with its ping's altitude, chosen by the
``altitude_source`` parameter as the node does; a summary of how many were mapped.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sss_canonical_ros.commands.options import add_survey_options, survey_source_from
from sss_canonical_ros.commands.progress import progress_bar
from sss_canonical_ros.evaluation.keypoints import DIRECTIONS, map_keypoints

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``sss-canonical map-keypoints``."""
    parser.description = (
        "Convert annotations (CSV with ping and column) between raw and canonical display "
        "columns, with each ping's altitude."
    )
    parser.add_argument("input", metavar="BAG_OR_XTF", type=Path,
                        help="the survey the annotations belong to (read only)")
    parser.add_argument("--input", dest="input_csv", metavar="CSV", type=Path, required=True,
                        help="annotations: header with ping and column, any other columns kept")
    parser.add_argument("--output", dest="output_csv", metavar="CSV", type=Path, required=True,
                        help="mapped annotations (refused if it exists)")
    parser.add_argument("--to", choices=DIRECTIONS, required=True,
                        help="canonical: input columns are raw; raw: input columns are canonical")
    add_survey_options(parser)  # e.g. -p altitude_source:=topic_then_sonar
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an existing output this package wrote")


def run(args: argparse.Namespace) -> int:
    """``sss-canonical map-keypoints``; returns the exit code."""
    source = survey_source_from(args)
    with progress_bar(args, "map-keypoints") as bar:
        summary = map_keypoints(source, args.input_csv, args.output_csv, args.to,
                                overwrite=args.overwrite, progress=bar.reach)
    if not args.quiet:
        print(summary.line(args.to, args.output_csv))
    return 0
