"""What every ``sss-canonical`` subcommand shares: exit codes, the survey options and the one
:class:`~sss_canonical_ros.io.survey.SurveySource` they make, and the mosaic options.

Exit codes, for every subcommand: 0 success; 1 bad input (a corrupt or truncated file, an
unknown topic, a refused parameter, an output that cannot be written, or an incomplete read: the
input holds fewer messages or bytes than it declares; a one-line reason on stderr, partial output
kept valid); 2 bad command line (argparse's usage error); 130, 143, 129 stopped by SIGINT
(Ctrl-C), SIGTERM, SIGHUP: 128 + the signal number, outputs closed and valid.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # imported when used: ``sss-canonical --help`` loads none of the library
    from sss_canonical_ros.io.survey import SurveySource
    from sss_canonical_ros.mosaic.options import MosaicOptions

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_CODES_HELP",
    "EXIT_HANGUP",
    "EXIT_INTERRUPTED",
    "EXIT_TERMINATED",
    "EXIT_OK",
    "EXIT_USAGE",
    "add_mosaic_options",
    "add_survey_options",
    "add_xtf_pair_option",
    "mosaic_options_from",
    "survey_source_from",
]

EXIT_OK = 0
EXIT_BAD_INPUT = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT
EXIT_TERMINATED = 143  # 128 + SIGTERM
EXIT_HANGUP = 129  # 128 + SIGHUP
#: The epilog of every subcommand's --help.
EXIT_CODES_HELP = (
    "Exit codes: 0 ok; 1 bad input, an output that cannot be written, or an incomplete read "
    "(fewer messages or bytes than the input declares): a one-line reason on stderr, partial "
    "output kept valid; 2 bad command line; 130 / 143 / 129 stopped by SIGINT / SIGTERM / "
    "SIGHUP (outputs closed and valid)."
)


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
    from sss_canonical_ros.io.parameter_file import resolve_parameters
    from sss_canonical_ros.io.survey import SurveySource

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
    from sss_canonical_ros.mosaic.accumulate import DEFAULT_MAX_GAP, Blend
    from sss_canonical_ros.mosaic.options import DEFAULT_MAX_MEMORY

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
    from sss_canonical_ros.mosaic.options import MosaicOptions

    png = getattr(args, "png", None)
    return MosaicOptions(str(output), args.resolution, args.crs, args.blend, args.weight_scale,
                         args.max_gap, args.max_memory, getattr(args, "overwrite", False),
                         png=None if png is None else str(png))
