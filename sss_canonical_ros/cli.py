"""``sss-canonical``: the command line (SPEC section 4). One module per subcommand.

Each subcommand module provides ``add_arguments(parser)`` and ``run(args) -> int``; it is
imported only when its subcommand is asked for, so ``sss-canonical --help`` stays instant.

Exit codes, for every subcommand: 0 success; 1 bad input (a corrupt or truncated file, an
unknown topic, a refused parameter: a one-line reason on stderr, partial output kept valid);
2 bad command line (argparse's usage error); 130 interrupted by Ctrl-C.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from pathlib import Path

from sss_canonical_ros import __version__
from sss_canonical_ros.errors import SssCanonicalError

__all__ = [
    "COMMANDS",
    "EXIT_BAD_INPUT",
    "EXIT_CODES_HELP",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_USAGE",
    "add_survey_options",
    "main",
]

EXIT_OK = 0
EXIT_BAD_INPUT = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
#: The epilog of every subcommand's --help.
EXIT_CODES_HELP = (
    "Exit codes: 0 ok; 1 bad input (a one-line reason on stderr, partial output kept valid); "
    "2 bad command line; 130 interrupted."
)

#: subcommand -> (module, one-line help). Add a line here to add a subcommand.
COMMANDS: dict[str, tuple[str, str]] = {
    "replay": ("sss_canonical_ros.replay", "bag or XTF survey -> canonical bag, PNG, NPZ"),
    "import-xtf": ("sss_canonical_ros.xtf_import", "XTF sidescan file -> rosbag2 bag + parameters"),
    "evenness": ("sss_canonical_ros.evenness", "flatness across incidence angle of every law"),
    "map-keypoints": ("sss_canonical_ros.keypoints", "annotations raw <-> canonical columns"),
    "sonar-altitude": ("sss_canonical_ros.sonar_altitude", "altitude from the seafloor return"),
    "simulate": ("sss_canonical_ros.sim.command", "simulated survey with ground truth"),
    "evaluate": ("sss_canonical_ros.evaluation.command", "patch-pair metrics, Tables I-III"),
    "figures": ("sss_canonical_ros.evaluation.figures_command", "Fig. 5 and patch-pair pictures"),
}


def add_survey_options(parser: argparse.ArgumentParser) -> None:
    """The options every subcommand reading a survey shares: ``--params``, ``-p``, the topics."""
    parser.add_argument("--params", metavar="FILE.yaml", type=Path,
                        help="the node's ROS parameter file (sss_canonical or /** section)")
    parser.add_argument("-p", "--param", metavar="NAME:=VALUE", action="append", default=[],
                        help="override one node parameter (repeatable)")
    parser.add_argument("--ping-topic", metavar="TOPIC",
                        help="ping topic of a bag (default: the only ping topic, else /sss/raw)")
    parser.add_argument("--altitude-topic", metavar="TOPIC",
                        help="altitude topic of a bag (default: the only altitude topic, else "
                        "/altitude)")


def _top_parser() -> argparse.ArgumentParser:
    lines = "\n".join(f"  {name:<16} {help_}" for name, (_, help_) in COMMANDS.items())
    parser = argparse.ArgumentParser(
        prog="sss-canonical",
        description="Sidescan sonar to a canonical representation, offline.",
        epilog=f"commands:\n{lines}\n\nRun 'sss-canonical COMMAND --help' for its options.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("command", nargs="?", choices=sorted(COMMANDS), metavar="COMMAND")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``sss-canonical``; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in COMMANDS:
        parser = _top_parser()
        parser.parse_args(argv[:1] or ["--help"])
        return EXIT_USAGE
    name, rest = argv[0], argv[1:]
    module_name, help_ = COMMANDS[name]
    module = importlib.import_module(module_name)
    parser = argparse.ArgumentParser(prog=f"sss-canonical {name}", description=help_,
                                     epilog=EXIT_CODES_HELP)
    module.add_arguments(parser)
    args = parser.parse_args(rest)
    try:
        return int(module.run(args) or EXIT_OK)
    except SssCanonicalError as e:
        print(f"sss-canonical {name}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"sss-canonical {name}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
