"""Play a recorded bag onto ROS 2 topics at its recorded pace: ``sss-canonical play``.

What ``ros2 bag play`` does, for rehearsing the live node where the ``ros2`` command line is not
installed (a ``make venv`` environment has rclpy and the message packages, not ros2cli):

- each message of the chosen topics is published on its topic (``remap`` renames) at its log
  time's place in the recording, ``rate`` times as fast (io/playback.py, ``Pace``), as the bytes
  the bag stores (``Publisher.publish`` of serialized bytes: nothing is decoded, so a ping's
  values are the recorded ones bit for bit). A topic whose message package Python cannot import
  is not played, and said so (:attr:`PlaySummary.not_played`);
- with ``clock_hz`` > 0 (``--clock``, 40 Hz by default as ``ros2 bag play --clock``) the bag's
  time is published on ``/clock`` (``rosgraph_msgs/msg/Clock``, best effort, depth 1, as
  rosbag2 does and rclpy's time source subscribes) at that frequency, first at the pass's start,
  so that a node with ``use_sim_time`` stamps headerless altitudes in the recording's time;
- QoS: reliable, volatile, keep last 50 by default, which every subscriber of the node's
  inputs matches (the node subscribes best effort, docs/spec.md section 3, and a best-effort
  subscription takes a reliable publisher), and which loses nothing on loopback when the node
  overrides its inputs to reliable; ``best_effort`` publishes as a sensor driver does.
  ``/tf_static`` is transient local, as tf2 expects;
- ``loop`` plays the bag again from ``start_offset`` (the bag clock goes back to it, as with
  ``ros2 bag play --loop``), ``start_offset`` (s) starts that far into the recording, ``delay``
  (s) waits before each pass (``/clock`` holds the pass's start meanwhile),
  ``wait_for_subscribers`` (s) waits, up to that long, until every topic played has a
  subscriber (a volatile publisher's first messages are lost otherwise);
- ``should_stop`` is polled between messages and at least every 50 ms while waiting: the
  command returns it for SIGINT, SIGTERM and SIGHUP, so a stop ends the play cleanly, the node
  and its context destroyed, whatever was published counted.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from sss_canonical_ros.errors import BagError, SssCanonicalError
from sss_canonical_ros.io.playback import Pace, Recording
from sss_canonical_ros.render.table import fields

__all__ = ["CLOCK_TOPIC", "DEFAULT_CLOCK_HZ", "PlayIncomplete", "PlayOptions", "PlaySummary",
           "message_class", "play"]

CLOCK_TOPIC = "/clock"
#: ``ros2 bag play --clock`` with no value publishes at 40 Hz (ros2bag's ``const=40``).
DEFAULT_CLOCK_HZ = 40.0
#: The history depth of each publisher (the node's input depth, ros/interface.py).
DEPTH = 50
_POLL = 0.05  # s: the longest wait between two looks at should_stop


@dataclass(frozen=True)
class PlayOptions:
    """How to play (the module docstring says what each does)."""

    rate: float = 1.0
    clock_hz: float = 0.0  # 0: no /clock
    loop: bool = False
    start_offset: float = 0.0  # s into the recording
    topics: tuple[str, ...] = ()  # empty: every topic
    remap: Mapping[str, str] = field(default_factory=dict)
    delay: float = 0.0  # s before each pass
    wait_for_subscribers: float = 0.0  # s at most
    best_effort: bool = False

    def check(self) -> None:
        """SssCanonicalError naming the first option out of its range."""
        if not (self.rate > 0 and self.rate < float("inf")):
            raise SssCanonicalError(f"--rate must be a positive number, got {self.rate:g}")
        if not (self.clock_hz >= 0 and self.clock_hz < float("inf")):
            raise SssCanonicalError(f"--clock must be a positive frequency, got "
                                    f"{self.clock_hz:g} Hz")
        for name, value in (("--start-offset", self.start_offset), ("--delay", self.delay),
                            ("--wait-for-subscribers", self.wait_for_subscribers)):
            if not (value >= 0 and value < float("inf")):
                raise SssCanonicalError(f"{name} must be >= 0 s, got {value:g}")


@dataclass
class PlaySummary:
    """What a play published."""

    source: str = ""
    published: dict[str, int] = field(default_factory=dict)  # topic played on -> messages
    not_played: dict[str, str] = field(default_factory=dict)  # bag topic -> why
    clock_messages: int = 0
    passes: int = 0  # passes begun (more than 1 with loop)
    seconds: float = 0.0
    stopped: bool = False  # by should_stop

    def lines(self) -> list[str]:
        """The summary as the command prints it."""
        total = sum(self.published.values())
        played = ", ".join(f"{t} {n}" for t, n in self.published.items()) or "nothing"
        return fields([
            ("input", self.source),
            ("played", f"{total} messages: {played}"),
            *([("clock", f"{CLOCK_TOPIC} {self.clock_messages} messages")]
              if self.clock_messages else []),
            *(("skipped", f"{t}: {why}") for t, why in self.not_played.items()),
            ("time", f"{self.seconds:.2f} s, {self.passes} pass"
                     f"{'es' if self.passes != 1 else ''}"
                     + (", stopped" if self.stopped else "")),
        ])


class PlayIncomplete(SssCanonicalError):
    """The bag failed part-way (truncated, corrupt): :attr:`summary` says what was played."""

    def __init__(self, reason: str, summary: PlaySummary) -> None:
        super().__init__(reason)
        self.summary = summary


def message_class(msgtype: str) -> type:
    """The Python class of ``pkg/msg/Name``; ImportError saying which package is missing."""
    package, _, name = msgtype.partition("/msg/")
    try:
        return getattr(importlib.import_module(f"{package}.msg"), name)
    except (ImportError, AttributeError):
        raise ImportError(f"no Python message package provides {msgtype} (install "
                          f"{package} for this Python)") from None


def _qos(topic: str, best_effort: bool) -> QoSProfile:
    latched = topic == "/tf_static"
    return QoSProfile(
        reliability=(ReliabilityPolicy.BEST_EFFORT if best_effort and not latched
                     else ReliabilityPolicy.RELIABLE),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE),
        history=HistoryPolicy.KEEP_LAST, depth=DEPTH)


class _Publishing:
    """The player's node: a publisher per topic played, the clock, the waits."""

    def __init__(self, node: Node, options: PlayOptions, should_stop: Callable[[], bool]) -> None:
        self.node, self.options, self.should_stop = node, options, should_stop
        self.publishers: dict[str, Publisher] = {}
        self.clock = (node.create_publisher(Clock, CLOCK_TOPIC, QoSProfile(
            depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)) if options.clock_hz else None)
        self.next_tick = float("inf")
        self.pace: Pace | None = None

    def start_pass(self, start_ns: int) -> None:
        """Bag time ``start_ns`` plays after the delay; the clock ticks from now, holding
        ``start_ns`` through the delay (a node then has the bag's time before any message)."""
        now = time.monotonic()
        self.pace = Pace(start_ns, self.options.rate, now + self.options.delay)
        if self.clock is not None:
            self.next_tick = now

    def wait_until(self, wall: float, summary: PlaySummary) -> bool:
        """Until ``wall`` (monotonic s), ticking the clock; False when told to stop."""
        while True:
            if self.should_stop():
                return False
            now = time.monotonic()
            if self.clock is not None and self.pace is not None and self.next_tick <= now:
                stamp = max(self.pace.start_ns, self.pace.bag_time_ns(self.next_tick))
                sec, nanosec = divmod(stamp, 1_000_000_000)
                msg = Clock()
                msg.clock.sec, msg.clock.nanosec = int(sec), int(nanosec)
                self.clock.publish(msg)
                summary.clock_messages += 1
                self.next_tick += 1.0 / self.options.clock_hz
                continue
            if now >= wall:
                return True
            time.sleep(min(wall, self.next_tick, now + _POLL) - now)

    def wait_for_subscribers(self) -> None:
        deadline = time.monotonic() + self.options.wait_for_subscribers
        while time.monotonic() < deadline and not self.should_stop():
            if all(p.get_subscription_count() > 0 for p in self.publishers.values()):
                return
            time.sleep(_POLL)


def _publishers(play: _Publishing, rec: Recording, options: PlayOptions,
                summary: PlaySummary) -> dict[str, str]:
    """A publisher per playable topic; ``{bag topic: topic played on}``."""
    leave_out = (CLOCK_TOPIC,) if options.clock_hz else ()
    if options.clock_hz and CLOCK_TOPIC in rec.topics:
        summary.not_played[CLOCK_TOPIC] = "the bag's own clock (--clock publishes one)"
    played: dict[str, str] = {}
    for info in rec.choose(options.topics, leave_out):
        try:
            msg_class = message_class(info.msgtype)
        except ImportError as e:
            summary.not_played[info.topic] = str(e)
            continue
        name = options.remap.get(info.topic, info.topic)
        play.publishers[info.topic] = play.node.create_publisher(
            msg_class, name, _qos(name, options.best_effort))
        played[info.topic] = name
        summary.published[name] = 0
    if not played:
        raise SssCanonicalError(f"nothing to play in {rec.path}: "
                                + ("; ".join(f"{t}: {w}" for t, w in summary.not_played.items())
                                   or "no topic chosen"))
    return played


def _one_pass(play: _Publishing, rec: Recording, played: dict[str, str],
              summary: PlaySummary, progress: Callable[[int], None] | None) -> bool:
    """Every message once; False when told to stop."""
    options = play.options
    summary.passes += 1
    offset_ns = int(round(options.start_offset * 1e9))
    play.start_pass(rec.start_ns + offset_ns)
    assert play.pace is not None
    for m in rec.messages(list(played), offset_ns):
        if not play.wait_until(play.pace.due(m.log_time_ns), summary):
            return False
        play.publishers[m.topic].publish(bytes(m.data))
        summary.published[played[m.topic]] += 1
        if progress is not None:
            progress(1)
    return True


def play(source: str | Path, options: PlayOptions = PlayOptions(), *,
         should_stop: Callable[[], bool] = lambda: False,
         progress: Callable[[int], None] | None = None,
         on_start: Callable[[int], None] | None = None) -> PlaySummary:
    """Play the bag ``source`` (rosbag2 folder or ``.mcap``) as :class:`PlayOptions` say.

    ``on_start(messages per pass)`` is called once the publishers exist, ``progress(1)`` after
    each message. Returns the summary; SssCanonicalError for a bad option or a bag it cannot
    open or play, :class:`PlayIncomplete` (with the summary) for one that fails part-way.
    """
    options.check()
    summary = PlaySummary(source=str(source))
    start = time.monotonic()
    context = rclpy.Context()
    # The command handles the stop signals (should_stop); rclpy must not take SIGINT.
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = Node("sss_canonical_player", context=context, start_parameter_services=False,
                    enable_rosout=False)
        with Recording(source) as rec:
            play_ = _Publishing(node, options, should_stop)
            played = _publishers(play_, rec, options, summary)
            if on_start is not None:
                on_start(sum(rec.topics[t].count for t in played))
            play_.wait_for_subscribers()
            try:
                while _one_pass(play_, rec, played, summary, progress) and options.loop:
                    pass
            except BagError as e:  # what was played before the fault stays played
                raise PlayIncomplete(str(e), summary) from None
            summary.stopped = should_stop()
    finally:
        summary.seconds = time.monotonic() - start
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    return summary
