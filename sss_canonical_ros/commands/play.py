"""``sss-canonical play INPUT [--clock [HZ]] [--rate R] [--topics T ...] [--loop] ...``.

Plays a recorded bag onto its ROS 2 topics at its recorded pace (:mod:`sss_canonical_ros.ros.
player`), for rehearsing the live node without the ``ros2`` command line: the options are
``ros2 bag play``'s (``--clock`` 40 Hz when given no value, ``--rate``, ``--topics``,
``--loop``, ``--start-offset``, ``--remap``, ``--delay``), plus ``--wait-for-subscribers``.
An ``.xtf`` input is first imported into a temporary bag exactly as ``import-xtf`` does
(``/sss/raw``, ``/altitude`` Range, ``/pose``), removed afterwards; the parameters the node then
needs are printed. SIGINT, SIGTERM and SIGHUP end the play cleanly (exit 130, 143, 129).
"""

from __future__ import annotations

import argparse
import contextlib
import tempfile
from collections.abc import Iterator
from pathlib import Path

from sss_canonical_ros.commands.progress import progress_bar
from sss_canonical_ros.errors import SssCanonicalError
from sss_canonical_ros.io.formats import InputFormat, input_format
from sss_canonical_ros.io.xtf_import import import_xtf
from sss_canonical_ros.replay.signals import StopSignals
from sss_canonical_ros.ros.player import DEFAULT_CLOCK_HZ, PlayIncomplete, PlayOptions, play

__all__ = ["add_arguments", "run"]


class _Stopped(KeyboardInterrupt):
    """A stop signal ended the play (the entry point exits 128 + ``signum``)."""

    def __init__(self, signum: int) -> None:
        super().__init__()
        self.signum = signum


def _remap(text: str) -> tuple[str, str]:
    old, sep, new = text.partition(":=")
    if not sep or not old or not new:
        raise argparse.ArgumentTypeError(f"a remapping is FROM:=TO, got {text!r}")
    return old, new


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``sss-canonical play``."""
    parser.description = (
        "Play a recorded bag (rosbag2 folder, .mcap, or .xtf through import-xtf's conversion) "
        "onto its ROS 2 topics at the recorded pace, as 'ros2 bag play' does: rehearse the "
        "live node without a ROS install."
    )
    parser.add_argument("input", metavar="INPUT", type=Path,
                        help="rosbag2 folder, .mcap or .xtf file (read only)")
    parser.add_argument("--clock", metavar="HZ", type=float, nargs="?", const=DEFAULT_CLOCK_HZ,
                        default=0.0, help="publish the bag's time on /clock at HZ (default "
                        f"{DEFAULT_CLOCK_HZ:g}) for nodes with use_sim_time")
    parser.add_argument("-r", "--rate", metavar="R", type=float, default=1.0,
                        help="play R times as fast as recorded (default 1)")
    parser.add_argument("--topics", metavar="TOPIC", nargs="+", default=[],
                        help="play only these topics (default: all)")
    parser.add_argument("-l", "--loop", action="store_true",
                        help="play again from the start (offset) at the end, until stopped")
    parser.add_argument("--start-offset", metavar="S", type=float, default=0.0,
                        help="start S seconds into the recording")
    parser.add_argument("-m", "--remap", metavar="FROM:=TO", nargs="+", type=_remap,
                        default=[], help="publish the bag's topic FROM on TO")
    parser.add_argument("-d", "--delay", metavar="S", type=float, default=0.0,
                        help="wait S seconds before playing (each loop)")
    parser.add_argument("--wait-for-subscribers", metavar="S", type=float, default=0.0,
                        help="before playing, wait up to S seconds until every topic played "
                        "has a subscriber")
    parser.add_argument("--best-effort", action="store_true",
                        help="publish best effort, as a sensor driver does (default reliable, "
                        "which every subscriber matches)")


@contextlib.contextmanager
def _as_bag(path: Path, quiet: bool) -> Iterator[Path]:
    """``path`` itself, or for an XTF a temporary bag import-xtf made of it (then removed)."""
    if input_format(path) is not InputFormat.XTF:
        yield path
        return
    with tempfile.TemporaryDirectory(prefix="sss-canonical-play-") as tmp:
        summary = import_xtf(path, Path(tmp) / "bag")
        if not quiet:
            given = " ".join(f"-p {k}:={v}" for k, v in (summary.params or {}).items())
            print(f"imported {summary.pings} pings of {path} (import-xtf); the node needs: "
                  f"--ros-args {given}")
        yield Path(tmp) / "bag"


def run(args: argparse.Namespace) -> int:
    """``sss-canonical play``; returns the exit code."""
    options = PlayOptions(rate=args.rate, clock_hz=args.clock, loop=args.loop,
                          start_offset=args.start_offset, topics=tuple(args.topics),
                          remap=dict(args.remap), delay=args.delay,
                          wait_for_subscribers=args.wait_for_subscribers,
                          best_effort=args.best_effort)
    options.check()  # before an XTF is imported
    if not args.input.exists():
        raise SssCanonicalError(f"{args.input} does not exist")
    with StopSignals() as stop, _as_bag(args.input, args.quiet) as bag:
        bar = progress_bar(args, "play", unit="msg")

        def on_start(per_pass: int) -> None:
            if not args.loop:
                bar.reach(0, per_pass)

        try:
            summary = play(bag, options, should_stop=lambda: stop.signum is not None,
                           progress=bar.advance, on_start=on_start)
        except PlayIncomplete as e:
            bar.close()
            if not args.quiet:
                print("\n".join(e.summary.lines()))
            raise
        finally:
            bar.close()
        summary.source = str(args.input)
        if not args.quiet:
            print("\n".join(summary.lines()))
        if stop.signum is not None:
            raise _Stopped(stop.signum)
    return 0
