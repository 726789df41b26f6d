"""``sss-canonical evenness``: how evenly each Lambertian law flattens a survey across incidence.

The command line of :func:`sss_canonical_ros.evaluation.evenness.measure_evenness` (the metric
is described there): a table on stdout (CV and the mean per angle bin relative to the law's
overall mean), optionally ``--json`` (the same numbers) and ``--png`` (mean per angle bin for
every law).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sss_canonical_ros.commands.options import add_survey_options, survey_source_from
from sss_canonical_ros.commands.progress import progress_bar
from sss_canonical_ros.evaluation.evenness import EVENNESS_JSON, evenness_figure, measure_evenness
from sss_canonical_ros.files import PNG, check_output
from sss_canonical_ros.render.plots import save_figure

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``sss-canonical evenness``."""
    parser.description = (
        "Evenness of the canonical waterfall across incidence angle, for the laws none, cos, "
        "cos2, cot and adaptive: the coefficient of variation of the mean per 5 deg incidence "
        "bin from nadir_angle_deg to 85 deg (0 = flat)."
    )
    parser.add_argument("input", metavar="BAG_OR_XTF", type=Path,
                        help="rosbag2 folder, .mcap or .xtf file (read only)")
    add_survey_options(parser)
    parser.add_argument("--json", metavar="FILE", type=Path, help="also write the numbers here")
    parser.add_argument("--png", metavar="FILE", type=Path,
                        help="also plot the mean per angle bin of every law")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace existing outputs this package wrote")


def run(args: argparse.Namespace) -> int:
    """``sss-canonical evenness``; returns the exit code."""
    for path, fmt in ((args.json, EVENNESS_JSON), (args.png, PNG)):
        if path is not None:
            check_output(path, args.overwrite, fmt)  # before the survey is read
    source = survey_source_from(args)
    with progress_bar(args, "evenness") as bar:
        report = measure_evenness(source, progress=bar.reach)
    if not args.quiet:
        print("\n".join(report.lines()))
    if args.json is not None:
        report.write_json(args.json, overwrite=args.overwrite)
    if args.png is not None:
        save_figure(evenness_figure(report), args.png, overwrite=args.overwrite)
    return 0
