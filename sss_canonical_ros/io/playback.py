"""A recorded bag as ``sss-canonical play`` plays it: the topics chosen, each message's
serialized bytes, and when each is due (ROS-free; ros/player.py publishes them).

**Pace** (as ``ros2 bag play``): the bag's first log time (over all its topics, so that a
``--topics`` choice keeps its place in the recording), plus ``start_offset``, plays at the
pass's start; a message logged ``dt`` of bag time later is due ``dt / rate`` of wall time
later. A bag clock (``/clock``) at wall time ``w`` reads ``start + (w - wall_start) * rate``.

>>> pace = Pace(start_ns=1_000_000_000, rate=2.0, wall_start=10.0)
>>> pace.due(3_000_000_000), pace.bag_time_ns(11.0)
(11.0, 3000000000)

**Messages** are read one at a time in log-time order and never decoded: the bytes a ROS 2
publisher sends (CDR with its encapsulation header) are what rosbag2 stores, so any message
type plays, its definition or not. A bag that ends early or is corrupt raises BagError after
the messages before the fault (io/bags.py).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

from sss_canonical_ros.errors import BagError
from sss_canonical_ros.io.bags import RawMessage, TopicInfo, open_bag

__all__ = ["Pace", "Recording"]


@dataclass(frozen=True)
class Pace:
    """Bag time <-> wall time (``time.monotonic`` s) of one pass of a recording."""

    start_ns: int  # the bag time that plays at wall_start
    rate: float  # bag seconds per wall second
    wall_start: float

    def due(self, log_time_ns: int) -> float:
        """The wall time at which a message logged at ``log_time_ns`` is published."""
        return self.wall_start + (log_time_ns - self.start_ns) * 1e-9 / self.rate

    def bag_time_ns(self, wall: float) -> int:
        """The bag time at wall time ``wall`` (what ``/clock`` then reads)."""
        return self.start_ns + int(round((wall - self.wall_start) * self.rate * 1e9))


class Recording:
    """``with Recording(path) as rec:`` a rosbag2 folder or ``.mcap``, open for playing.

    ``rec.topics`` are the bag's topics, ``rec.start_ns`` its first log time; each call of
    :meth:`messages` is one pass over the chosen topics from an offset.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._cm: Any = None
        self._bag: Any = None
        self.start_ns = 0

    def __enter__(self) -> Recording:
        self._cm = open_bag(self.path)
        self._bag = self._cm.__enter__()
        try:
            first = next(iter(self._bag.raw_messages(self._bag.topics)), None)
            if first is None:
                raise BagError(f"{self.path} holds no messages")
        except BaseException:
            self.__exit__(None, None, None)
            raise
        self.start_ns = first.log_time_ns
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self._cm is not None:
            self._cm.__exit__(exc_type, exc, tb)
            self._cm = self._bag = None

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """``{topic: TopicInfo}`` of the bag."""
        return dict(self._bag.topics)

    def choose(self, wanted: Sequence[str], leave_out: Sequence[str] = ()) -> list[TopicInfo]:
        """The topics to play: ``wanted`` (all when empty) less ``leave_out``; BagError naming
        what the bag holds for a wanted topic it does not have."""
        topics = self.topics
        missing = [t for t in wanted if t not in topics]
        if missing:
            raise BagError(f"{self.path} has no topic {', '.join(missing)} (it holds "
                           f"{self._bag.describe()})")
        names = list(wanted) if wanted else sorted(topics)
        return [topics[t] for t in names if t not in leave_out]

    def messages(self, topics: Sequence[str], start_offset_ns: int = 0) -> Iterator[RawMessage]:
        """One pass: the messages on ``topics`` logged at or after the bag's start plus
        ``start_offset_ns``, in log-time order."""
        begin = self.start_ns + start_offset_ns
        for m in self._bag.raw_messages(topics):
            if m.log_time_ns >= begin:
                yield m
