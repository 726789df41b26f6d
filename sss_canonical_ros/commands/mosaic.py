"""``sss-canonical mosaic INPUT... -o MOSAIC.tif --resolution M [--crs CRS]``: a GeoTIFF mosaic.

The command line of :func:`sss_canonical_ros.mosaic.run.make_mosaic`: every input (rosbag2
folder, ``.mcap`` or ``.xtf``) is read with ``replay``'s parameters and through its pipeline,
each canonical row placed by its ping's pose into one raster, written as a tiled, compressed
GeoTIFF with overviews (docs/mosaic.md). Bad input gives one line and exit 1; a corrupt input
leaves the mosaic of what was read before it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sss_canonical_ros.commands.options import (
    add_mosaic_options,
    add_survey_options,
    mosaic_options_from,
    survey_source_from,
)
from sss_canonical_ros.commands.progress import progress_bar
from sss_canonical_ros.mosaic.run import make_mosaic

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``sss-canonical mosaic``."""
    parser.description = (
        "Place the canonical rows of one or more surveys (rosbag2 folders, .mcap, .xtf) by "
        "their poses into one georeferenced GeoTIFF (float32, NaN nodata, tiled, DEFLATE, "
        "overviews), in bounded memory."
    )
    parser.add_argument("inputs", metavar="INPUT", type=Path, nargs="+",
                        help="rosbag2 folder, .mcap or .xtf file with poses (read only)")
    parser.add_argument("-o", "--output", metavar="MOSAIC.tif", type=Path, required=True,
                        help="the GeoTIFF to write (refused if it exists)")
    add_mosaic_options(parser, resolution_required=True)
    add_survey_options(parser)
    parser.add_argument("--png", metavar="FILE", type=Path,
                        help="also draw a preview PNG with a scale bar and a north arrow")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace existing outputs this package wrote")


def run(args: argparse.Namespace) -> int:
    """``sss-canonical mosaic``; returns the exit code (bad input raises SssCanonicalError)."""
    source = survey_source_from(args)
    options = mosaic_options_from(args, args.output)
    with progress_bar(args, "mosaic") as bar:
        summary = make_mosaic(source, options, bar.advance)
    if not args.quiet:
        print("\n".join(summary.lines()))
    return 0
