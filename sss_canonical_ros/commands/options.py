"""The options subcommands share, and the one typed object each set of them makes: the survey
options (``--params``, ``-p``, the topics, ``--xtf-pair``) make one
:class:`~sss_canonical_ros.io.survey.SurveySource` (:func:`survey_source_from`), the mosaic
options of ``mosaic`` and ``batch --mosaic`` one
:class:`~sss_canonical_ros.mosaic.options.MosaicOptions` (:func:`mosaic_options_from`).
The exit codes are in :mod:`.exits`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sss_canonical_ros.io.parameter_file import resolve_parameters
from sss_canonical_ros.io.survey import SurveySource
from sss_canonical_ros.mosaic.accumulate import DEFAULT_MAX_GAP, Blend
from sss_canonical_ros.mosaic.options import DEFAULT_MAX_MEMORY, MosaicOptions

__all__ = [
    "add_mosaic_options",
    "add_survey_options",
    "add_xtf_pair_option",
    "mosaic_options_from",
    "survey_source_from",
]


def add_survey_options(parser: argparse.ArgumentParser) -> None:
    """The options every subcommand reading a survey shares: ``--params``, ``-p``, the topics
    and ``--xtf-pair``; :func:`survey_source_from` makes them one SurveySource."""
    parser.add_argument("--params", metavar="FILE.yaml", type=Path,
                        help="the node's ROS parameter file (sss_canonical or /** section)")
    parser.add_argument("-p", "--param", metavar="NAME:=VALUE", action="append", default=[],
                        help="override one node parameter (repeatable)")
    parser.add_argument("--ping-topic", metavar="TOPIC",
                        help="ping topic of a bag (default: the only ping topic, else /sss/raw)")
    parser.add_argument("--altitude-topic", metavar="TOPIC",
                        help="altitude topic of a bag (default: the only altitude topic, else "
                        "/altitude)")
    add_xtf_pair_option(parser)


def add_xtf_pair_option(parser: argparse.ArgumentParser) -> None:
    """``--xtf-pair N``: the sidescan channel pair of a dual-frequency XTF file (io.xtf)."""
    parser.add_argument("--xtf-pair", metavar="N", type=int, default=0,
                        help="XTF only: which port/starboard channel pair to read, in the "
                        "file header's order (0, the first, by default; 1 is the second "
                        "frequency of a dual-frequency sonar)")


def survey_source_from(args: argparse.Namespace) -> SurveySource:
    """The one SurveySource of a command line: its inputs (``args.inputs``, or ``args.input``
    when given) and the survey options of :func:`add_survey_options` (or of
    :func:`add_xtf_pair_option` alone), the parameter file and overrides read and checked here
    (ConfigError with the reason)."""
    inputs = getattr(args, "inputs", None)
    if inputs is None:
        inputs = [] if getattr(args, "input", None) is None else [args.input]
    given: dict[str, object] = {}
    if hasattr(args, "param"):
        given = resolve_parameters(args.params, args.param)
    return SurveySource(inputs, given, ping_topic=getattr(args, "ping_topic", None),
                        altitude_topic=getattr(args, "altitude_topic", None),
                        xtf_pair=args.xtf_pair)


def add_mosaic_options(group: argparse._ActionsContainer, resolution_required: bool) -> None:
    """The options of a mosaic, shared by ``mosaic`` and ``batch --mosaic``: ``--resolution``,
    ``--crs``, ``--blend``, ``--weight-scale``, ``--max-gap``, ``--max-memory``."""
    group.add_argument("--resolution", metavar="M", type=float, required=resolution_required,
                       help="mosaic pixel size, m")
    group.add_argument("--crs", metavar="CRS",
                       help="the CRS to mosaic in (e.g. EPSG:32633); needed when the inputs' "
                       "CRSs differ")
    group.add_argument("--blend", choices=[b.value for b in Blend], default=Blend.WEIGHTED.value,
                       help="weighted: mean weighted by s/(s+|offset|) (default); nearest: "
                       "the bin nearest its track")
    group.add_argument("--weight-scale", metavar="M", type=float,
                       help="s of the weight, m (default: a quarter of the swath half-width)")
    group.add_argument("--max-gap", metavar="M", type=float, default=DEFAULT_MAX_GAP,
                       help=f"pings farther apart are not joined (default {DEFAULT_MAX_GAP:g})")
    group.add_argument("--max-memory", metavar="MB", type=float, default=DEFAULT_MAX_MEMORY,
                       help="memory for raster tiles (per task in a batch); the rest is "
                       f"spooled to disk (default {DEFAULT_MAX_MEMORY:g})")


def mosaic_options_from(args: argparse.Namespace, output: Path) -> MosaicOptions:
    """The one MosaicOptions of the options of :func:`add_mosaic_options` (checked where they
    are used: ``MosaicOptions.check``), for the GeoTIFF ``output``; ``args.png`` (the preview)
    and ``args.overwrite`` where the command has them."""
    png = getattr(args, "png", None)
    return MosaicOptions(str(output), args.resolution, args.crs, args.blend, args.weight_scale,
                         args.max_gap, args.max_memory, getattr(args, "overwrite", False),
                         png=None if png is None else str(png))
