"""``sss-canonical pairs INPUT... -o DIR [--size 20] [--raw DIR_RAW]``: loop-closure patch pairs.

The command line of :func:`sss_canonical_ros.mosaic.pairs.survey_pairs`: every input is one
survey line with poses, read with ``replay``'s parameters through its pipeline. Where two lines
see the same seafloor (their footprints from the poses), co-registered canonical patch pairs of
``--size`` m are cut with the keypoint correspondences the poses imply, in the format
``evaluate`` reads plus ``transform1``, ``transform2``, ``line1``, ``line2`` (docs/spec.md
section 6.2). ``--raw`` also writes the raw slant-range patches of the same places under the
same names, so that ``sss-canonical evaluate DIR --baseline DIR_RAW`` compares them as the
paper did.

Bad input, one line and exit 1: fewer than two inputs, an input without a pose, lines that do
not overlap (no pair), an existing pair file (without ``--overwrite``, or one that is not a
pair file).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sss_canonical_ros.commands.options import add_survey_options, survey_source_from
from sss_canonical_ros.commands.progress import progress_bar
from sss_canonical_ros.mosaic.pairs import survey_pairs

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``sss-canonical pairs``."""
    parser.description = ("Cut co-registered canonical patch pairs where survey lines overlap "
                          "(from their poses), with the keypoints the poses imply.")
    parser.add_argument("inputs", metavar="INPUT", type=Path, nargs="+",
                        help="two or more survey lines with poses (rosbag2, .mcap, .xtf)")
    parser.add_argument("-o", "--output", metavar="DIR", type=Path, required=True,
                        help="folder for the canonical pairs (.npz)")
    parser.add_argument("--size", metavar="M", type=float, default=20.0,
                        help="patch side, m (default 20)")
    parser.add_argument("--raw", metavar="DIR_RAW", type=Path,
                        help="also write the raw slant-range patches of the same places here")
    add_survey_options(parser)
    parser.add_argument("--overwrite", action="store_true",
                        help="replace existing pair files (only pair files)")


def run(args: argparse.Namespace) -> int:
    """``sss-canonical pairs``; returns the exit code (bad input raises SssCanonicalError)."""
    source = survey_source_from(args)
    with progress_bar(args, "pairs") as bar:
        written, raw_written = survey_pairs(source, args.size, args.output, args.raw,
                                            args.overwrite, bar.advance)
    if not args.quiet:
        print(f"pairs: {written} canonical pairs in {args.output}"
              + (f", {raw_written} raw pairs in {args.raw}" if args.raw else ""))
    return 0
