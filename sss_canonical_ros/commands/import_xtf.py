"""``sss-canonical import-xtf FILE.xtf -o BAG``: an XTF sidescan file as a rosbag2 bag.

The command line of :func:`sss_canonical_ros.io.xtf_import.import_xtf` (what the bag and
``BAG.params.yaml`` hold is described there): a summary of what was written; on a truncated or
corrupt file, what was written before the fault, and the fault in one line (exit 1).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sss_canonical_ros.commands.options import add_xtf_pair_option, survey_source_from
from sss_canonical_ros.commands.progress import progress_bar
from sss_canonical_ros.errors import XtfError
from sss_canonical_ros.io.xtf_import import import_xtf

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``sss-canonical import-xtf``."""
    parser.description = (
        "Import an XTF sidescan file into a new rosbag2 (MCAP, zstd) bag: /sss/raw Image rows "
        "at the sonar's bit depth, /altitude sensor_msgs/Range and /pose PoseStamped (UTM), "
        "stamped at each ping's time; the sonar's slant resolution, beam geometry and pose "
        "topic in the bag's metadata (replay reads them) and in BAG.params.yaml (for the live "
        "node)."
    )
    parser.add_argument("input", metavar="FILE.xtf", type=Path, help="XTF file (read only)")
    parser.add_argument("-o", "--output", metavar="BAG", type=Path, required=True,
                        help="new rosbag2 folder to write (refused if it exists)")
    add_xtf_pair_option(parser)
    parser.add_argument("--overwrite", action="store_true",
                        help="replace existing outputs this package wrote")


def run(args: argparse.Namespace) -> int:
    """``sss-canonical import-xtf``; returns the exit code."""
    source = survey_source_from(args)
    try:
        with progress_bar(args, "import-xtf") as bar:
            summary = import_xtf(source, args.output, overwrite=args.overwrite,
                                 progress=bar.reach)
    except XtfError as e:
        if not args.quiet and e.summary is not None:
            print("\n".join(e.summary.lines()))
            print(f"stopped after {e.summary.pings} pings")
        raise
    if not args.quiet:
        print("\n".join(summary.lines()))
    return 0
