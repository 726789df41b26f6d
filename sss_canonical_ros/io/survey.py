"""A recorded survey (rosbag2 folder, bare ``.mcap``, or ``.xtf``) as a stream of pings with
their altitudes, associated exactly as the live node does it (core.altitude.AltitudeBuffer).

Streaming: messages are read and decoded one at a time in log-time order; only the pings that
wait for their altitude are held (a window of ``max_altitude_age`` of bag time, at most
:data:`MAX_PENDING` pings).

**Altitude association in replay.** A ping is looked up in the altitude buffer, as in the node,
but not before the bag has shown what the node could only wait for: it is held back until an
altitude sample at or after its stamp has been read, or the bag's log time has passed its stamp
+ ``max_altitude_age``, or the bag ends. So a ping bracketed by two altitude samples is
interpolated between them (where a live node receiving the later sample late would have held
the older one), and the hold / stale / no_altitude rules are the node's. Headerless altitude
messages (Float32, Float64) are stamped with their log time; a ping without a header (or with a
zero stamp) is stamped with its log time.

**Default topics.** Without ``ping_topic``, the ping topic is the only topic of a ping type
(:data:`~sss_canonical_ros.io.messages.PING_TYPES`), else ``/sss/raw`` if it is one of them;
likewise the altitude topic among the altitude types, else ``/altitude``. Anything else is a
:class:`~sss_canonical_ros.errors.BagError` listing what the bag holds.

**XTF** goes through the importer's conversion in memory: each ping's ``SensorPrimaryAltitude``
is an altitude sample at the ping's time (none where the sonar wrote 0), and the ping's slant
resolution comes from its slant range and sample count.

**Pose** (docs/spec.md section 6.1). A bag's pose comes from the ``pose_topic`` parameter
(``nav_msgs/msg/Odometry`` or ``geometry_msgs/msg/PoseStamped``; a name without the leading
``/`` is looked up with it), associated like the altitude (``core.pose.PoseBuffer``,
``max_pose_age``): a ping also waits for a pose sample at or after its stamp, or for the log
time to pass its stamp + ``max_pose_age``. The position stays in the message's frame, whose id
is the run's ``crs``; samples in another frame than the first one's are ignored and counted
(:attr:`Survey.pose_ignored`), as are pose messages that do not decode. An XTF ping's pose is
its own navigation record (``io.navigation.xtf_pose``: UTM in the first fix's zone; a ping
without a fix has no pose).

Each associated ping then goes through the run's :class:`~sss_canonical_ros.core.pipeline.
PingPipeline` (``Survey.pipeline``), which decides its slant resolution and its altitude under
``altitude_source`` (with the pitch where the input records it, XTF); the replayer transforms
with the same pipeline. ``SurveyPing.altitude_from`` says which source was used.
"""

from __future__ import annotations

import math
import os
from collections import deque
from collections.abc import Callable, Collection, Iterable, Iterator, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from sss_canonical_ros.core.altitude import AltitudeBuffer, AltitudeLookup
from sss_canonical_ros.core.altitude_bridge import AltitudeBridge, bridge_anchor, wants_bridge
from sss_canonical_ros.core.bottom import SonarAltitude
from sss_canonical_ros.core.enums import AltitudeSource, PingStatus, PoseStatus
from sss_canonical_ros.core.pipeline import PingPipeline
from sss_canonical_ros.core.pose import (
    NAN_POSE,
    NO_POSE,
    Pose,
    PoseBuffer,
    PoseFrame,
    PoseLookup,
)
from sss_canonical_ros.errors import BagError, PingFormatError, SssCanonicalError
from sss_canonical_ros.io.bags import open_bag
from sss_canonical_ros.io.formats import InputFormat, input_format
from sss_canonical_ros.io.messages import ALTITUDE_TYPES, PING_TYPES, decode_altitude, decode_ping
from sss_canonical_ros.io.navigation import (
    POSE_TYPES,
    PoseSample,
    UtmProjector,
    decode_pose,
    xtf_pose,
)
from sss_canonical_ros.io.sonar_metadata import TOPIC_PARAMETERS, read_sonar_metadata
from sss_canonical_ros.io.xtf import read_xtf, read_xtf_header

__all__ = [
    "BAD_MESSAGE",
    "DEFAULT_ALTITUDE_TOPIC",
    "DEFAULT_PING_TOPIC",
    "MAX_PENDING",
    "XTF_FRAME_ID",
    "ns_to_seconds",
    "Survey",
    "SurveyPing",
    "SurveySource",
    "read_survey",
]

BAD_MESSAGE = PingStatus.BAD_MESSAGE
#: A ping read but not yet associated has no altitude (yet): the association replaces it.
_UNASSOCIATED = PingStatus.NO_ALTITUDE
DEFAULT_PING_TOPIC = "/sss/raw"
DEFAULT_ALTITUDE_TOPIC = "/altitude"
XTF_FRAME_ID = "sss"
#: At most this many pings wait for their altitude (bounds memory on odd stamps).
MAX_PENDING = 1024

_EMPTY = np.zeros(0, dtype=np.uint8)


@dataclass(frozen=True, init=False)
class SurveySource:
    """How to read one or more surveys: the inputs, the node parameters given (as from
    ``--params`` and ``-p``), the ping and altitude topics (None: the defaults; the pose topic
    is the ``pose_topic`` parameter) and the XTF channel pair. Made once from the command line
    (``commands.options.survey_source_from``) and given to every reader: :class:`Survey`,
    ``replay``, ``canonical_chunks``, the batch, the mosaic, the evaluation tools.

    A reader takes a source of one input (:attr:`path`); :meth:`each` gives one per input. A
    plain path reads as a source with everything else at its default (:meth:`of`).

    >>> s = SurveySource("line.xtf", {"ground_resolution": 0.1}, xtf_pair=1)
    >>> s.path, s.params, s.xtf_pair
    (PosixPath('line.xtf'), {'ground_resolution': 0.1}, 1)
    >>> [one.path.name for one in SurveySource(["a.xtf", "b_bag"]).each()]
    ['a.xtf', 'b_bag']
    >>> s.with_params({"altitude_source": "sonar"}).params
    {'ground_resolution': 0.1, 'altitude_source': 'sonar'}
    """

    paths: tuple[Path, ...]
    params: Mapping[str, object]
    ping_topic: str | None
    altitude_topic: str | None
    xtf_pair: int

    def __init__(self, paths: str | os.PathLike[str] | Iterable[str | os.PathLike[str]] = (),
                 params: Mapping[str, object] | None = None, *, ping_topic: str | None = None,
                 altitude_topic: str | None = None, xtf_pair: int = 0) -> None:
        many = (paths,) if isinstance(paths, (str, os.PathLike)) else tuple(paths)
        object.__setattr__(self, "paths", tuple(Path(p) for p in many))
        object.__setattr__(self, "params", dict(params or {}))  # a copy: the caller's stays
        object.__setattr__(self, "ping_topic", ping_topic)
        object.__setattr__(self, "altitude_topic", altitude_topic)
        object.__setattr__(self, "xtf_pair", xtf_pair)

    @classmethod
    def of(cls, source: SurveySource | str | os.PathLike[str]) -> SurveySource:
        """``source`` itself, or a source of that one path with every option at its default."""
        return source if isinstance(source, SurveySource) else cls(source)

    @property
    def path(self) -> Path:
        """The one input of a source of one input (ValueError for several or none)."""
        if len(self.paths) != 1:
            raise ValueError(f"a reader takes a survey source of one input, not "
                             f"{len(self.paths)}: use SurveySource.each()")
        return self.paths[0]

    def each(self) -> tuple[SurveySource, ...]:
        """One source per input, with the same parameters, topics and pair."""
        return tuple(self.for_input(p) for p in self.paths)

    def for_input(self, path: str | os.PathLike[str]) -> SurveySource:
        """A source of the one input ``path``, read as this one reads its inputs."""
        return replace(self, paths=(Path(path),))

    def with_params(self, params: Mapping[str, object]) -> SurveySource:
        """The same source with ``params`` over its given parameters."""
        return replace(self, params={**self.params, **params})

    @property
    def reading(self) -> dict[str, object]:
        """The topics and pair as a mapping (what, besides the parameters, shapes the rows)."""
        return {"ping_topic": self.ping_topic, "altitude_topic": self.altitude_topic,
                "xtf_pair": self.xtf_pair}


@dataclass(frozen=True)
class SurveyPing:
    """One ping of a survey with the altitude at its stamp.

    ``row`` is the ``(2n,)`` display row in its native sample type (empty for a bad message);
    ``altitude`` is NaN unless ``reason`` is ``ok``; ``reason`` is ``ok``, an AltitudeBuffer
    reason (``no_altitude``, ``stale_altitude``, ``invalid_altitude``), the sonar's
    ``no_sonar_altitude`` or ``bad_message`` (:class:`~sss_canonical_ros.core.enums.PingStatus`);
    ``slant_resolution`` (m) is the one the pipeline transforms the ping with (the input's
    own from XTF, Sidescan and RawSonarImage unless the parameter is given; None only before
    the decision and for a bad message). ``detail`` says what was wrong with a bad message.
    ``topic_altitude`` is the topic's altitude at the stamp (NaN: none) and ``sonar`` the sonar
    estimator's answer where ``altitude_source`` ran it.
    """

    stamp_ns: int
    log_time_ns: int
    frame_id: str
    row: np.ndarray
    altitude: float
    reason: PingStatus
    slant_resolution: float | None
    detail: str = ""
    pitch: float = 0.0  # deg (REP 103: positive nose down), the ping's own record (XTF), else 0
    altitude_from: AltitudeSource = AltitudeSource.TOPIC  # where ``altitude`` came from
    topic_altitude: float = math.nan
    sonar: SonarAltitude | None = None
    slant_resolution_from: str = ""  # parameter, input or default (core.pipeline.PingDecision)
    pose: Pose = NAN_POSE  # the pose at the ping's stamp (NaN fields unless pose_reason is ok)
    pose_reason: PoseStatus = NO_POSE  # ok, no_pose or stale_pose (core.pose)
    roll_deg: float = 0.0  # the roll the beam pattern takes (the pipeline's decision; 0: level)
    altitude_bridged: bool = False  # the sonar's pick failed: bridged (core.altitude_bridge)

    @property
    def has_pose(self) -> bool:
        """True when the ping has a pose."""
        return self.pose_reason == PoseStatus.OK

    @property
    def ok(self) -> bool:
        """True when the ping has an altitude and can be transformed."""
        return self.reason == PingStatus.OK


def ns_to_seconds(stamp_ns: int) -> float:
    """ns -> s exactly as ``stamp_seconds`` of a header (``sec + 1e-9 * nanosec``), so a ping
    and an altitude with the same stamp compare equal whichever way each was stamped."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return float(sec) + 1e-9 * float(nanosec)


@dataclass(frozen=True)
class _Altitude:
    log_time_ns: int
    stamp: float  # s
    value: float  # m


@dataclass(frozen=True)
class _Pose:
    log_time_ns: int
    stamp: float  # s
    sample: PoseSample


def _pick(topics: Mapping[str, str], kinds: Collection[str], given: str | None, default: str,
          what: str, holds: str) -> str:
    if given is not None:
        if given not in topics:
            raise BagError(f"{what} topic {given} is not in the bag; it holds {holds}")
        if topics[given] not in kinds:
            raise BagError(
                f"{what} topic {given} has type {topics[given]}, not one of {', '.join(kinds)}"
            )
        return given
    candidates = [t for t, ty in topics.items() if ty in kinds]
    if len(candidates) == 1:
        return candidates[0]
    if default in candidates:
        return default
    if not candidates:
        raise BagError(f"no {what} topic (of type {', '.join(kinds)}) in the bag; it holds {holds}")
    flag = "--ping-topic" if what == "ping" else "--altitude-topic"
    raise BagError(
        f"several {what} topics ({', '.join(candidates)}) and none is {default}: choose one "
        f"with {flag}; the bag holds {holds}"
    )


class Survey:
    """An open survey; iterate it for :class:`SurveyPing` in log-time order (once).

    Args:
        source: the input (a rosbag2 folder, a bare MCAP file, or an XTF file, told by their
            content, io.formats; never modified) and how to read it (:class:`SurveySource`:
            its parameters, checked here, the topics of a bag, the sidescan channel pair of a
            dual-frequency XTF file); a plain path reads with every option at its default.
        progress: called as ``progress(pings so far, ping_count)`` after each ping yielded.

    After iterating, :attr:`messages_read` says how far it got. Reading a truncated or corrupt
    file raises BagError / XtfError after every ping read before the fault has been yielded.
    """

    def __init__(
        self,
        source: SurveySource | str | Path,
        *,
        progress: Callable[[int, int | None], None] | None = None,
    ) -> None:
        source = SurveySource.of(source)
        self.source = source
        self.path = source.path
        self.xtf_pair = source.xtf_pair
        params = source.params
        ping_topic, altitude_topic = source.ping_topic, source.altitude_topic
        self._progress = progress
        given = dict(params)
        self.given = given
        #: Parameters the input itself sets (XTF file header, bag metadata) and where from.
        self.sonar_defaults: dict[str, float] = {}
        self.sonar_defaults_from = ""
        #: The one pipeline of this run: altitude and transform decisions (core.pipeline).
        self.pipeline = PingPipeline(params)
        parameters = self.pipeline.parameters
        self.max_altitude_age = parameters.max_altitude_age
        self.layout = parameters.input_layout
        self.altitude_source = parameters.altitude_source
        self.max_pose_age = parameters.max_pose_age
        #: The pose topic (bags; "" for none) and its type.
        self.pose_topic = parameters.pose_topic
        self.pose_type = ""
        self._frame = PoseFrame()
        self._pose_ignored = 0
        self._poses = PoseBuffer(max_age=self.max_pose_age)
        self._decide = _Decide(self.pipeline)
        #: The input's format, told by its content on opening (io.formats).
        self.format: InputFormat | None = None
        self.is_xtf = False
        self.ping_topic = ping_topic
        self.altitude_topic = altitude_topic
        self.ping_type = ""
        self.altitude_type = ""
        self.ping_count: int | None = None  # messages on the ping topic, when known up front
        self.holds = ""
        self.messages_read = 0
        self._bag_cm: Any = None  # io.bags.open_bag's context manager, once open
        self._bag: Any = None
        self._altitudes = AltitudeBuffer(max_age=self.max_altitude_age)

    @property
    def altitudes_refused(self) -> int:
        """Altitude samples refused as stamped too far after their log time
        (core.altitude.FUTURE_TOLERANCE)."""
        return self._altitudes.refused

    # -- opening -------------------------------------------------------------------------

    def __enter__(self) -> Survey:
        self.format = input_format(self.path)  # refuses what this version does not read
        self.is_xtf = self.format is InputFormat.XTF
        if self.is_xtf:
            if self.ping_topic is not None or self.altitude_topic is not None:
                raise SssCanonicalError("an XTF file has no topics: drop --ping-topic and "
                                        "--altitude-topic")

            self.ping_topic, self.ping_type = "(XTF sonar pings)", "XTF"
            self.altitude_topic, self.altitude_type = "(SensorPrimaryAltitude)", "XTF"
            self.pose_topic, self.pose_type = "(navigation records)", "XTF"
            self.holds = "XTF sonar packets"
            header = read_xtf_header(self.path)
            if 0 <= self.xtf_pair < len(header.pairs):
                self._take_defaults(header.geometry(self.xtf_pair), "file header")
            return self

        # What the bag says of its sonar and pose topic (import-xtf), under the given.
        meta = read_sonar_metadata(self.path)
        if meta.get("pose_topic") and "pose_topic" not in self.given:
            self.pose_topic = str(meta["pose_topic"])
        self._bag_cm = open_bag(self.path)
        bag = self._bag_cm.__enter__()
        try:
            infos = bag.topics
            if bag.recovered and not infos:
                raise BagError(f"{self.path} is truncated before its first message: "
                               f"{bag.recovered.split(';')[0]}")
            types = {t: i.msgtype for t, i in infos.items()}
            self.holds = bag.describe()
            self.ping_topic = _pick(types, PING_TYPES, self.ping_topic, DEFAULT_PING_TOPIC,
                                    "ping", self.holds)
            if (self.altitude_topic is None and self.altitude_source is not AltitudeSource.TOPIC
                    and not any(ty in ALTITUDE_TYPES for ty in types.values())):
                self.altitude_topic = None  # no altitude at all: the sonar's own serves
            else:
                self.altitude_topic = _pick(types, tuple(ALTITUDE_TYPES), self.altitude_topic,
                                            DEFAULT_ALTITUDE_TOPIC, "altitude", self.holds)
            if self.pose_topic:
                self.pose_topic = self._pick_pose(types)
                self.pose_type = types[self.pose_topic]
        except BaseException:
            self._bag_cm.__exit__(None, None, None)
            raise
        self._take_defaults({k: float(v) for k, v in meta.items() if k not in TOPIC_PARAMETERS},
                            "bag metadata")
        self.ping_type = types[self.ping_topic]
        self.altitude_type = types[self.altitude_topic] if self.altitude_topic else ""
        self.ping_count = infos[self.ping_topic].count
        self._bag = bag
        return self

    def _pick_pose(self, types: Mapping[str, str]) -> str:
        name = self.pose_topic
        for candidate in (name, "/" + name.lstrip("~/")):
            if candidate in types:
                if types[candidate] not in POSE_TYPES.values():
                    raise BagError(f"pose topic {candidate} has type {types[candidate]}, not "
                                   f"one of {', '.join(POSE_TYPES.values())}")
                return candidate
        raise BagError(f"pose topic {name} is not in the bag; it holds {self.holds}")

    @property
    def crs(self) -> str:
        """The run's CRS or frame of the poses ("" until a pose has been read)."""
        return self._frame.frame

    @property
    def pose_ignored(self) -> int:
        """Pose samples not used: in another frame than the first, undecodable, or stamped
        too far after their log time (core.altitude.FUTURE_TOLERANCE)."""
        return self._pose_ignored + self._poses.refused

    @property
    def has_pose_source(self) -> bool:
        """True when the pings get a pose (an XTF's records, or a bag's pose topic)."""
        return bool(self.pose_topic)

    def _take_defaults(self, defaults: Mapping[str, float], origin: str) -> None:
        """Parameters the input sets, as defaults under the user's: the pipeline is remade."""
        taken = {k: v for k, v in defaults.items() if k not in self.given}
        if not taken:
            return
        self.sonar_defaults, self.sonar_defaults_from = dict(taken), origin
        params = {**taken, **self.given}
        self.pipeline = PingPipeline(
            params, fixed_slant_resolution="slant_resolution" in self.given)
        self._decide = _Decide(self.pipeline)

    def parameter_sources(self) -> dict[str, str]:
        """Where each sonar and method parameter in use comes from: ``parameter`` (given),
        ``file header`` / ``bag metadata`` (the input's own), ``each ping`` (the slant
        resolution an XTF, Sidescan or RawSonarImage ping carries) or ``default``."""
        out: dict[str, str] = {}
        for name in ("slant_resolution", "first_sample_range", "depression_deg",
                     "beam_width_deg", "lambertian_law", "altitude_source"):
            if name in self.given:
                out[name] = "parameter"
            elif name in self.sonar_defaults:
                out[name] = self.sonar_defaults_from
            elif name == "slant_resolution" and (self.is_xtf or self.ping_type in (
                    "marine_acoustic_msgs/msg/Sidescan", "marine_acoustic_msgs/msg/RawSonarImage")):
                out[name] = "each ping"
            else:
                out[name] = "default"
        return out

    def parameter_line(self) -> str:
        """``name value (source), ...`` of :meth:`parameter_sources`, as the summaries print."""
        values = self.pipeline.parameters.as_dict()
        parts = []
        for name, origin in self.parameter_sources().items():
            value = values[name]
            text = f"{value:.6g}" if isinstance(value, float) else f"{value}"
            parts.append(f"{name} {text} ({origin})" if origin != "each ping"
                         else f"{name} from each ping")
        return ", ".join(parts)

    def __exit__(self, *exc: object) -> None:
        if self._bag_cm is not None:
            self._bag_cm.__exit__(None, None, None)
            self._bag_cm = self._bag = None

    def describe(self) -> str:
        """``path: pings TOPIC (TYPE), altitude ...`` naming the altitude source in use."""
        sonar = "the sonar's first seafloor return"
        if self.is_xtf:
            pings, recorded = "XTF sonar pings", "their SensorPrimaryAltitude"
            pose = ", pose from their navigation records"
        else:
            pings = f"pings {self.ping_topic} ({self.ping_type})"
            recorded = (f"{self.altitude_topic} ({self.altitude_type})" if self.altitude_topic
                        else "")
            pose = f", pose {self.pose_topic} ({self.pose_type})" if self.pose_topic else ""
        source = self.altitude_source
        if source is AltitudeSource.SONAR or not recorded:
            altitude = f"altitude from {sonar}" + ("" if source is AltitudeSource.SONAR or recorded
                                                    else " (the input records none)")
        elif source is AltitudeSource.TOPIC:
            altitude = f"altitude from {recorded}"
        else:
            altitude = f"altitude from {recorded}, else {sonar}"
        return f"{self.path}: {pings}, {altitude}{pose}"

    # -- reading -------------------------------------------------------------------------

    def _pose_event(self, t: int, sample: PoseSample | None) -> _Pose | None:
        """A pose sample as an event, or None (counted) when it cannot be used."""
        if sample is None:
            return None
        if not self._frame.admit(sample.crs):
            self._pose_ignored += 1
            return None
        stamp = sample.stamp if sample.stamp is not None else ns_to_seconds(t)
        return _Pose(t, stamp, sample)

    def _bag_events(self) -> Iterator[SurveyPing | _Altitude | _Pose]:
        ping_topic, ping_type, layout = self.ping_topic, self.ping_type, self.layout
        topics = ([ping_topic] + ([self.altitude_topic] if self.altitude_topic else [])
                  + ([self.pose_topic] if self.pose_topic else []))
        for m in self._bag.messages(topics):
            self.messages_read = self._bag.read_count
            t = m.log_time_ns
            if m.topic == ping_topic:
                if m.message is None:
                    yield SurveyPing(t, t, "", _EMPTY, math.nan, BAD_MESSAGE, None, m.error)
                    continue
                try:
                    ping = decode_ping(ping_type, m.message, layout)
                except PingFormatError as e:
                    yield SurveyPing(t, t, "", _EMPTY, math.nan, BAD_MESSAGE, None, str(e))
                    continue
                stamp = ping.stamp_ns if ping.stamp_ns is not None else t
                yield SurveyPing(
                    stamp, t, ping.frame_id, ping.row, math.nan, _UNASSOCIATED,
                    ping.slant_resolution
                )
            elif m.topic == self.pose_topic:
                try:
                    event = self._pose_event(t, decode_pose(m.msgtype, m.message))
                except PingFormatError:
                    event = None
                    self._pose_ignored += 1
                if event is not None:
                    yield event
            elif m.message is not None:
                try:
                    stamp_s, value = decode_altitude(m.msgtype, m.message, ns_to_seconds(t))
                except (AttributeError, PingFormatError):
                    continue  # an altitude message that does not decode is no sample
                yield _Altitude(t, stamp_s, value)

    def _xtf_events(self) -> Iterator[SurveyPing | _Altitude | _Pose]:
        projector = UtmProjector()
        for p in read_xtf(self.path, pair=self.xtf_pair):
            self.messages_read = p.index + 1
            t = p.stamp_ns
            if not p.ok:  # one bad ping costs nothing else (io.xtf)
                yield SurveyPing(t, t, XTF_FRAME_ID, _EMPTY, math.nan, BAD_MESSAGE, None, p.bad)
                continue
            if math.isfinite(p.altitude):
                yield _Altitude(t, ns_to_seconds(t), p.altitude)
            # The ping's own record is its pose, exactly (no interpolation between records).
            event = self._pose_event(t, xtf_pose(p, projector, ns_to_seconds(t)))
            pose, reason = NAN_POSE, NO_POSE
            if event is not None:
                s = event.sample
                pose = Pose(s.x, s.y, s.heading_deg, s.roll_deg, s.pitch_deg)
                reason = PoseStatus.OK
            yield SurveyPing(t, t, XTF_FRAME_ID, p.row, math.nan, _UNASSOCIATED,
                             p.slant_resolution,
                             pitch=-p.pitch, pose=pose, pose_reason=reason)  # REP 103

    def __iter__(self) -> Iterator[SurveyPing]:
        events = self._xtf_events() if self.is_xtf else self._bag_events()
        # An XTF ping carries its own pose; a bag's pings are associated with the pose topic.
        poses = self._poses if self.has_pose_source and not self.is_xtf else None
        pings: Iterator[SurveyPing] = map(self._decide,
                                          _associate(events, self._altitudes, poses))
        bridge = self.pipeline.parameters.sonar_bridge_time
        if self.altitude_source is not AltitudeSource.TOPIC and bridge > 0:
            pings = _bridged(pings, AltitudeBridge(bridge))
        return pings if self._progress is None else self._counted(pings, self._progress)

    def _counted(self, pings: Iterator[SurveyPing], progress: Callable[[int, int | None], None]
                 ) -> Iterator[SurveyPing]:
        for n, ping in enumerate(pings, start=1):
            yield ping
            progress(n, self.ping_count)


class _Decide:
    """The pipeline's decision (core.pipeline) applied to each associated ping, in order."""

    def __init__(self, pipeline: PingPipeline) -> None:
        self.pipeline = pipeline

    def __call__(self, ping: SurveyPing) -> SurveyPing:
        if ping.reason == BAD_MESSAGE:
            return ping
        topic = AltitudeLookup(ping.altitude, ping.reason, math.nan)
        pose = PoseLookup(ping.pose, ping.pose_reason, math.nan)
        d = self.pipeline.decide(ping.row, topic, slant_resolution=ping.slant_resolution,
                                 pitch_deg=ping.pitch, pose=pose)
        return replace(ping, altitude=d.altitude, reason=d.reason, altitude_from=d.source,
                       slant_resolution=d.slant_resolution, topic_altitude=d.topic_altitude,
                       sonar=d.sonar, slant_resolution_from=d.slant_resolution_from,
                       roll_deg=d.roll_deg)


def _bridged(pings: Iterator[SurveyPing], bridge: AltitudeBridge) -> Iterator[SurveyPing]:
    """The pings in their order, those whose sonar pick failed bridged over the track
    (core.altitude_bridge: the picks before and after the gap; a fixed lag)."""
    waiting: dict[int, SurveyPing] = {}

    def out(done: list[tuple[int, float]]) -> Iterator[SurveyPing]:
        for key, altitude in done:
            p = waiting.pop(key)
            if math.isfinite(altitude):
                p = replace(p, altitude=altitude, reason=PingStatus.OK,
                            altitude_from=AltitudeSource.SONAR, altitude_bridged=True)
            yield p

    try:
        for n, p in enumerate(pings):
            waiting[n] = p
            wants = p.reason != BAD_MESSAGE and wants_bridge(p.sonar, p.reason, p.altitude_from)
            yield from out(bridge.push(n, ns_to_seconds(p.stamp_ns), bridge_anchor(p.sonar),
                                       wants))
    except SssCanonicalError:  # a fault of the input after these pings: they are still whole
        yield from out(bridge.flush())
        raise
    yield from out(bridge.flush())


def _associate(events: Iterator[SurveyPing | _Altitude | _Pose], buffer: AltitudeBuffer,
               poses: PoseBuffer | None = None) -> Iterator[SurveyPing]:
    """Give each ping its altitude and (``poses`` not None) its pose, in the order the pings
    came (see the module docstring)."""
    max_age = buffer.max_age
    pending: deque[SurveyPing] = deque()
    newest = -math.inf  # stamp of the newest altitude sample read, s
    # Without a pose source no ping waits for a pose.
    newest_pose = math.inf if poses is None else -math.inf
    wait_ns = int(max_age * 1e9)
    pose_wait_ns = int((poses.max_age if poses is not None else 0.0) * 1e9)

    def resolve(p: SurveyPing) -> SurveyPing:
        if p.reason == BAD_MESSAGE:  # nothing to look up
            return p
        stamp = ns_to_seconds(p.stamp_ns)
        look = buffer.at(stamp)
        if poses is None:
            return replace(p, altitude=look.altitude, reason=look.reason)
        where = poses.at(stamp)
        return replace(p, altitude=look.altitude, reason=look.reason, pose=where.pose,
                       pose_reason=where.reason)

    def ready(head: SurveyPing, now: int) -> bool:
        if head.reason == BAD_MESSAGE or len(pending) > MAX_PENDING:
            return True
        stamp = ns_to_seconds(head.stamp_ns)
        altitude = newest >= stamp or now > head.stamp_ns + wait_ns
        pose = newest_pose >= stamp or now > head.stamp_ns + pose_wait_ns
        return altitude and pose

    fault: SssCanonicalError | None = None
    try:
        for event in events:
            if isinstance(event, _Altitude):
                # The log time is when the recorder got it: a stamp far beyond is refused.
                if buffer.add(event.stamp, event.value, now=ns_to_seconds(event.log_time_ns)):
                    newest = max(newest, event.stamp)
            elif isinstance(event, _Pose):
                s = event.sample
                # Stamped far beyond its log time: refused, as an altitude would be.
                if poses is not None and poses.add(
                        event.stamp, s.x, s.y, s.heading_deg, s.roll_deg, s.pitch_deg,
                        now=ns_to_seconds(event.log_time_ns)):
                    newest_pose = max(newest_pose, event.stamp)
            else:
                pending.append(event)
            now = event.log_time_ns
            while pending and ready(pending[0], now):
                yield resolve(pending.popleft())
    except SssCanonicalError as e:  # a truncated or corrupt file: flush, then report it
        fault = e
    # The end of the bag (or its fault): what was read is all it can tell.
    while pending:
        yield resolve(pending.popleft())
    if fault is not None:
        raise fault


def read_survey(
    source: SurveySource | str | Path,
    *,
    progress: Callable[[int, int | None], None] | None = None,
) -> Iterator[SurveyPing]:
    """The pings of a rosbag2 folder, bare ``.mcap`` or ``.xtf`` with their altitudes, streamed.

    See :class:`Survey` (and the module docstring for the topic choice and the association).
    """
    with Survey(source, progress=progress) as survey:
        yield from survey
