"""``sss-canonical replay``: a recorded survey to a canonical bag.

The command line of :func:`sss_canonical_ros.replay.replay`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sss_canonical_ros.commands.options import add_survey_options, survey_source_from
from sss_canonical_ros.commands.progress import progress_bar
from sss_canonical_ros.replay import (
    CANONICAL_TOPIC,
    WATERFALL_TOPIC,
    ReplayIncomplete,
    ReplayInterrupted,
    replay,
)

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``sss-canonical replay``."""
    parser.description = (
        "Replay a recorded survey (rosbag2 folder with sqlite3 or MCAP storage, bare .mcap, or "
        ".xtf) through the canonical transform into a new rosbag2 (MCAP, zstd) bag holding "
        f"{CANONICAL_TOPIC}."
    )
    parser.add_argument("input", metavar="INPUT", type=Path,
                        help="rosbag2 folder, .mcap or .xtf file (read only)")
    parser.add_argument("-o", "--output", metavar="OUTPUT", type=Path, required=True,
                        help="new rosbag2 folder to write (refused if it exists)")
    add_survey_options(parser)
    parser.add_argument("--waterfall", action="store_true",
                        help=f"also write {WATERFALL_TOPIC} frames as the node publishes them")
    parser.add_argument("--png", metavar="FILE", type=Path,
                        help="write the whole canonical waterfall as a PNG (newest ping on top)")
    parser.add_argument("--png-raw", metavar="FILE", type=Path,
                        help="write the whole raw waterfall as a PNG")
    parser.add_argument("--figure", metavar="FILE", type=Path,
                        help="write the raw and canonical waterfalls as a labelled figure (PNG: "
                        "metres across track, pings along track, colour bars)")
    parser.add_argument("--png-width", metavar="PX", type=int,
                        help="shrink the PNGs to at most PX columns (one row per ping kept)")
    parser.add_argument("--npz", metavar="FILE", type=Path,
                        help="write the canonical array, stamps, altitudes and ground grid (.npz)")
    parser.add_argument("-j", "--jobs", type=int, default=1, metavar="N",
                        help="transform in N worker processes (default 1: in this process)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace existing outputs this package wrote")


def run(args: argparse.Namespace) -> int:
    """``sss-canonical replay``; returns the exit code (bad input raises SssCanonicalError)."""
    source = survey_source_from(args)
    bar = progress_bar(args, "replay")
    try:
        summary = replay(
            source, args.output, overwrite=args.overwrite, waterfall=args.waterfall,
            png=args.png, png_raw=args.png_raw, npz=args.npz, png_width=args.png_width,
            figure=args.figure, progress=bar.reach, jobs=args.jobs,
        )
    except (ReplayIncomplete, ReplayInterrupted) as e:
        bar.close()
        if not args.quiet:
            print("\n".join(e.summary.lines()))
        raise
    finally:
        bar.close()
    if not args.quiet:
        print("\n".join(summary.lines()))
    return 0
