"""``sss-canonical``: the entry point of the command line. One module per subcommand.

Each subcommand module provides ``add_arguments(parser)`` and ``run(args) -> int``; it is
imported only when its subcommand is asked for, so ``sss-canonical --help`` stays instant.

Exit codes, for every subcommand (the table is exits.EXIT_CODES_HELP): 0 success; 1 bad
input, an output that cannot be written, or an incomplete read (a one-line reason on stderr,
partial output kept valid); 2 bad command line (argparse's usage error, or no command at all);
130, 143, 129 stopped by SIGINT (Ctrl-C), SIGTERM, SIGHUP (outputs closed and valid).

Every subcommand has ``-q/--quiet`` and ``--progress`` (:mod:`.progress`).
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
from collections.abc import Sequence

from sss_canonical_ros import __version__
from sss_canonical_ros.commands.exits import (
    EXIT_BAD_INPUT,
    EXIT_CODES_HELP,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_USAGE,
)
from sss_canonical_ros.commands.progress import add_output_options
from sss_canonical_ros.errors import SssCanonicalError, os_error_line

__all__ = ["COMMANDS", "main"]

_P = "sss_canonical_ros.commands."
#: subcommand -> (module, one-line help). Add a line here to add a subcommand.
COMMANDS: dict[str, tuple[str, str]] = {
    "replay": (_P + "replay", "bag or XTF survey -> canonical bag, PNG, NPZ"),
    "import-xtf": (_P + "import_xtf", "XTF sidescan file -> rosbag2 bag + parameters"),
    "evenness": (_P + "evenness", "flatness across incidence angle of every law"),
    "map-keypoints": (_P + "map_keypoints", "annotations raw <-> canonical columns"),
    "sonar-altitude": (_P + "sonar_altitude", "altitude from the seafloor return"),
    "simulate": (_P + "simulate", "simulated survey with ground truth"),
    "evaluate": (_P + "evaluate", "patch-pair metrics, Tables I-III"),
    "figures": (_P + "figures", "Fig. 5 and patch-pair pictures"),
    "batch": (_P + "batch", "many surveys on Dask -> canonical bags, NPZ, manifest"),
    "mosaic": (_P + "mosaic", "surveys with poses -> georeferenced GeoTIFF mosaic"),
    "pairs": (_P + "pairs", "overlapping lines -> co-registered patch pairs"),
    "play": (_P + "play", "bag or XTF onto ROS 2 topics at its pace (rehearse live)"),
}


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
    if not argv:
        # No command is a usage error (exit 2), not a request for help.
        parser = _top_parser()
        parser.print_usage(sys.stderr)
        print("sss-canonical: error: a COMMAND is required (see 'sss-canonical --help')",
              file=sys.stderr)
        return EXIT_USAGE
    if argv[0] not in COMMANDS:
        _top_parser().parse_args(argv[:1])  # --help, --version, or an unknown command
        return EXIT_USAGE
    name, rest = argv[0], argv[1:]
    module_name, help_ = COMMANDS[name]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as e:  # a dependency of this command only (rclpy for play)
        print(f"sss-canonical {name}: error: this command needs the Python module {e.name!r}, "
              "which is not installed (ROS 2 modules come with a ROS 2 install)", file=sys.stderr)
        return EXIT_BAD_INPUT
    parser = argparse.ArgumentParser(prog=f"sss-canonical {name}", description=help_,
                                     epilog=EXIT_CODES_HELP)
    module.add_arguments(parser)
    add_output_options(parser)  # -q/--quiet and --progress, the same on every subcommand
    args = parser.parse_args(rest)
    try:
        return int(module.run(args) or EXIT_OK)
    except SssCanonicalError as e:
        print(f"sss-canonical {name}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt as e:
        # Ctrl-C, or SIGTERM / SIGHUP where the subcommand handles them (replay/signals.py).
        signum = int(getattr(e, "signum", signal.SIGINT))
        print(f"sss-canonical {name}: interrupted by {signal.Signals(signum).name}",
              file=sys.stderr)
        return EXIT_INTERRUPTED if signum == signal.SIGINT else 128 + signum
    except OSError as e:  # a full disk, a folder gone: one line, never a traceback
        print(f"sss-canonical {name}: error: {os_error_line(e)}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
