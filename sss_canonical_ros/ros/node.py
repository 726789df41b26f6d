"""The ROS 2 node ``sss_canonical`` (docs/spec.md section 3): a thin rclpy adapter around the core.

Per ping: :func:`~sss_canonical_ros.io.pings.image_to_ping` reads the Image,
:class:`~sss_canonical_ros.core.altitude.AltitudeBuffer` gives the altitude at its stamp,
:class:`~sss_canonical_ros.core.CanonicalTransform` makes the canonical row, which is published
with the input's header and pushed into the :class:`~sss_canonical_ros.render.waterfall.Waterfall`.

Topics are relative (``sss/raw``, ``altitude`` in; ``sss/canonical``, ``sss/waterfall`` out,
and ``sss/altitude_estimate`` when ``altitude_source`` is ``sonar`` or ``topic_then_sonar``),
so namespaces and remappings apply; ``/diagnostics`` is absolute (ros/interface.py lists them).
Inputs use sensor-data QoS (best effort, 50 deep), outputs are reliable; reliability,
durability, history and depth of each (not ``/diagnostics``) can be overridden at start with
``qos_overrides.<resolved topic>.<publisher|subscription>.<policy>`` parameters.
With ``pose_topic`` set, the node also reads the vehicle's pose there (``pose_type``: Odometry
or PoseStamped, input QoS; core.pose's buffer gives the pose at each ping's stamp, its roll
tilting the beam pattern per side when ``use_attitude``) and publishes each canonical ping's
pose on ``sss/canonical_pose`` (docs/spec.md section 6.1); ``/diagnostics`` counts the pings
without pose.

Threads: pings, altitudes, parameter changes and diagnostics run in the executor's one
thread (a single-threaded executor: rclpy's multi-threaded one added ~50 ms stalls at 50 Hz),
so a parameter change lands between two pings, never in the middle of one. The waterfall is
drawn and published by a thread of its own, woken by a timer at ``waterfall_rate``: drawing a
500 x 5000 picture takes 5-10 ms, which must not delay the pings behind it.

Exit codes of :func:`main`: 0 after SIGINT/SIGTERM, ``rclpy`` shutdown or ``-h``/``--help``,
1 when the start parameters or QoS overrides are refused (the reason is logged).
"""

from __future__ import annotations

import contextlib
import math
import sys
import threading
import time
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSPolicyKind,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.qos_overriding_options import InvalidQosOverridesError, QoSOverridingOptions
from sensor_msgs.msg import Image, PointCloud2, PointField, Range
from std_msgs.msg import Float32, Float64, Header

from sss_canonical_ros.core.altitude import (
    NO_ALTITUDE,
    STALE_ALTITUDE,
    AltitudeBuffer,
    AltitudeLookup,
    stamp_gap_hint,
)
from sss_canonical_ros.core.bottom import range_fields
from sss_canonical_ros.core.describe import describe_grid, describe_parameters
from sss_canonical_ros.core.enums import AltitudeSource, DiagnosticLevel, PingStatus
from sss_canonical_ros.core.frames import pose_frame_id
from sss_canonical_ros.core.geometry import GroundGrid
from sss_canonical_ros.core.parameters import (
    NODE_NAME,
    PARAMETERS,
    Parameters,
    ParameterSpec,
)
from sss_canonical_ros.core.pipeline import PingDecision, PingPipeline
from sss_canonical_ros.core.pose import PoseBuffer, PoseFrame, angles_to_quaternion
from sss_canonical_ros.core.stats import PingStats
from sss_canonical_ros.core.transform import ground_grid_for
from sss_canonical_ros.errors import ConfigError, GridError, PingFormatError
from sss_canonical_ros.io.altitude_msgs import altitude_sample, stamp_seconds
from sss_canonical_ros.io.cloud import POINT_FIELDS, cloud_fields, port_positive_offsets
from sss_canonical_ros.io.navigation import POSE_TYPES, decode_pose
from sss_canonical_ros.io.pings import canonical_image_fields, image_to_ping, mono8_image_fields
from sss_canonical_ros.render.waterfall import Waterfall
from sss_canonical_ros.ros.checks import check_topic_name, undeclared_overrides
from sss_canonical_ros.ros.interface import (
    INPUT,
    OUTPUT,
    OVERRIDABLE_POLICIES,
    QosDefaults,
    topic,
    usage,
    wants_help,
)

__all__ = [
    "ALTITUDE_MESSAGES",
    "POSE_MESSAGES",
    "INPUT_QOS",
    "OUTPUT_QOS",
    "SssCanonicalNode",
    "main",
    "parameter_descriptor",
]

#: Message class on the ``altitude`` topic for each ``altitude_type``.
ALTITUDE_MESSAGES: dict[str, type] = {"float32": Float32, "float64": Float64, "range": Range}

def _profile(defaults: QosDefaults) -> QoSProfile:
    """A fresh rclpy profile of ``defaults`` (rclpy overrides a profile in place)."""
    return QoSProfile(
        reliability=ReliabilityPolicy[defaults.reliability.upper()],
        durability=DurabilityPolicy[defaults.durability.upper()],
        history=HistoryPolicy[defaults.history.upper()],
        depth=defaults.depth,
    )


#: Inputs and outputs when no ``qos_overrides`` parameter says otherwise (ros/interface.py).
INPUT_QOS = _profile(INPUT)
OUTPUT_QOS = _profile(OUTPUT)

#: Message class on the pose topic for each ``pose_type`` (docs/spec.md section 6.1).
POSE_MESSAGES: dict[str, type] = {"odometry": Odometry, "pose_stamped": PoseStamped}
_LEVELS = {DiagnosticLevel.OK: DiagnosticStatus.OK, DiagnosticLevel.WARN: DiagnosticStatus.WARN,
           DiagnosticLevel.ERROR: DiagnosticStatus.ERROR}
_TRANSFORM_FIELDS = tuple(p.name for p in PARAMETERS if p.transform)
_NAMES = frozenset(p.name for p in PARAMETERS)
DIAGNOSTICS_PERIOD = 1.0  # s
#: The point layout of sss/canonical/cloud (io/cloud.py), as PointField messages.
_POINT_FIELDS = [PointField(name=n, offset=o, datatype=t, count=c) for n, o, t, c in POINT_FIELDS]


def parameter_descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """The ROS descriptor of one parameter: its description, range or choices; writable."""
    description = spec.description
    constraints = ""
    descriptor = ParameterDescriptor(name=spec.name, read_only=False)
    if spec.choices:
        constraints = f"one of: {', '.join(spec.choices)}"
        description = f"{description} ({constraints})"
    if spec.low is not None and spec.high is not None:
        constraints = f"in [{spec.low:g}, {spec.high:g}]"
        if spec.type is float:
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high), step=0.0)
            ]
        elif spec.type is int:
            descriptor.integer_range = [
                IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)
            ]
    descriptor.description = description
    descriptor.additional_constraints = constraints
    return descriptor


class SssCanonicalNode(Node):
    """Sidescan pings in, canonical pings, a waterfall and diagnostics out.

    Raises ConfigError (or rclpy's ParameterException) when the start parameters are refused.
    """

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        try:
            for spec in PARAMETERS:
                self.declare_parameter(spec.name, spec.default, parameter_descriptor(spec))
            self._params = Parameters.from_mapping(
                {spec.name: self.get_parameter(spec.name).value for spec in PARAMETERS}
            )
        except (ConfigError, ParameterException):
            self.destroy_node()
            raise
        self._pipeline = PingPipeline(self._params, fixed_slant_resolution=True, live=True)
        self._altitudes = AltitudeBuffer(max_age=self._params.max_altitude_age)
        self._poses = PoseBuffer(max_age=self._params.max_pose_age)
        self._pose_frame = PoseFrame()  # the poses' frame: the first pose's (section 6.1)
        self._stats = PingStats()
        self._stamp_hint = ""  # logged once: pings and altitudes on two clocks (core.altitude)
        self._pending: Parameters | None = None
        self._pending_lock = threading.Lock()
        self._waterfall: Waterfall | None = None
        self._waterfall_grid: GroundGrid | None = None
        self._last_header = Header()
        self._published: tuple[Waterfall | None, int] = (None, 0)
        self._samples_per_side = 0  # of the last ping read, to check new parameters against
        self._cloud_offsets: tuple[GroundGrid | None, np.ndarray] = (None, np.zeros(0))

        try:
            self._canonical_pub = self._publisher(Image, "sss/canonical")
            self._waterfall_pub = self._publisher(Image, "sss/waterfall")
            self._estimate_pub = self._publisher(Range, "sss/altitude_estimate")
            self._pose_pub = self._publisher(PoseStamped, "sss/canonical_pose")
            self._cloud_pub = self._publisher(PointCloud2, "sss/canonical/cloud")
            self._diagnostics_pub = self.create_publisher(
                DiagnosticArray, "/diagnostics", _profile(topic("/diagnostics").qos))
            # The altitude and pose subscriptions are created first so that, when one of them
            # and a ping are both waiting, the ping is taken last.
            self._altitude_sub = self._subscribe_altitude()
            self._pose_sub = self._subscribe_pose()
            self._ping_sub = self._subscription(Image, "sss/raw", self._on_ping)
        except ConfigError:
            self.destroy_node()
            raise
        self._diagnostics_timer = self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics)
        self._waterfall_wanted = threading.Event()
        self._stopping = False
        self._waterfall_thread = threading.Thread(
            target=self._waterfall_loop, name="waterfall", daemon=True
        )
        self._waterfall_thread.start()
        self._waterfall_timer = self.create_timer(
            1.0 / self._params.waterfall_rate, self._waterfall_wanted.set
        )
        self.add_on_set_parameters_callback(self._on_set_parameters)
        for warning in undeclared_overrides(self):  # a typo must not pass in silence
            self.get_logger().warning(warning)
        self.get_logger().info(
            f"canonical transform ready: {self._ping_sub.topic_name} -> "
            f"{self._canonical_pub.topic_name}, altitude {self._altitude_sub.topic_name} "
            f"({self._params.altitude_type})"
        )
        self.get_logger().info(f"configuration: {describe_parameters(self._params)}")

    @property
    def parameters(self) -> Mapping[str, object]:
        """The configuration the node runs with now (changes wait for the next ping)."""
        return self._params.as_dict()

    # -- per ping ------------------------------------------------------------------------------

    def _on_ping(self, msg: Image) -> None:
        start = time.perf_counter()
        self._apply_pending()
        self._stats.count_in()
        try:
            raw = image_to_ping(msg, self._params.input_layout)
        except PingFormatError as e:
            self._skip(PingStatus.BAD_MESSAGE, str(e))
            return
        stamp = stamp_seconds(msg.header.stamp)
        self._samples_per_side = raw.shape[0] // 2
        try:
            canonical, lookup, choice = self._process(raw, stamp, msg.header)
        except GridError as e:  # it would fix a grid too large: the next sane ping may fix it
            self._skip(PingStatus.OVERSIZED_GRID, str(e))
            return
        except ValueError as e:  # a ping the transform cannot take; never a crash
            self._skip(PingStatus.BAD_MESSAGE, str(e))
            return
        if canonical is None:
            age = f", newest altitude {lookup.age:.3f} s old" if lookup.age > 0 else ""
            self._skip(choice.reason, f"ping at {stamp:.3f} s{age}")
            if not self._stamp_hint and choice.reason in (NO_ALTITUDE, STALE_ALTITUDE):
                newest = self._altitudes.newest
                self._stamp_hint = stamp_gap_hint(
                    stamp, newest[0] if newest else None, self._params.max_altitude_age)
                if self._stamp_hint:
                    self.get_logger().warning(self._stamp_hint)  # once: it says what to do
            return
        self._canonical_pub.publish(Image(header=msg.header, **canonical_image_fields(canonical)))
        if self._params.publish_cloud:
            self._publish_cloud(msg.header, canonical, choice.altitude)
        if self._pose_sub is not None:
            self._publish_pose(msg.header, choice)
        self._push_waterfall(msg.header, canonical)
        from_sonar = choice.source is AltitudeSource.SONAR
        self._stats.count_out(time.perf_counter() - start, choice.altitude,
                              0.0 if from_sonar else lookup.age, from_sonar, choice.bridged)

    def _process(
        self, raw: np.ndarray, stamp: float, header: Header
    ) -> tuple[np.ndarray | None, AltitudeLookup, PingDecision]:
        """One ping ``(2n,)`` at ``stamp`` (s): its altitude, then its canonical row ``(2m,)``.

        The pipeline (core.pipeline) decides the altitude from the topic's lookup and the
        sonar's estimate as ``altitude_source`` says; where the estimator ran, its estimate
        goes out on ``sss/altitude_estimate``. The row is None when the ping has no usable
        altitude (``decision.reason`` says why).
        """
        lookup = self._altitudes.at(stamp)
        pose = self._poses.at(stamp) if self._pose_sub is not None else None
        decision = self._pipeline.decide(raw, lookup, pose=pose, stamp=stamp)
        if decision.sonar is not None:
            config = self._pipeline.config_for(decision.slant_resolution)
            fields = range_fields(decision.sonar, config, raw.shape[0] // 2)
            self._estimate_pub.publish(Range(header=header, **fields))
        if not decision.ok:
            return None, lookup, decision
        row = self._pipeline.canonicalize(raw, np.array([decision.altitude]),
                                          decision.slant_resolution, decision.roll_deg or None)
        return row, lookup, decision

    def _publish_cloud(self, header: Header, canonical: np.ndarray, altitude: float) -> None:
        """The row as a PointCloud2 in the ping's frame (io/cloud.py) on sss/canonical/cloud."""
        grid, offsets = self._cloud_offsets
        if grid != self._pipeline.grid or offsets.shape != canonical.shape:
            grid = self._pipeline.grid
            assert grid is not None  # a canonical row has fixed it
            offsets = port_positive_offsets(grid)
            self._cloud_offsets = (grid, offsets)
        self._cloud_pub.publish(PointCloud2(header=header, fields=_POINT_FIELDS,
                                            **cloud_fields(canonical, offsets, altitude)))

    def _publish_pose(self, header: Header, decision: PingDecision) -> None:
        """The ping's pose on ``sss/canonical_pose`` at the ping's stamp, or count its lack."""
        if not decision.has_pose:
            self._stats.count_ping_pose(False, math.nan)
            return
        p = decision.pose
        qx, qy, qz, qw = (float(v) for v in angles_to_quaternion(p.heading_deg, p.roll_deg,
                                                                  p.pitch_deg))
        out = PoseStamped(
            header=Header(stamp=header.stamp,
                          frame_id=pose_frame_id(self._pose_frame.frame,
                                                 self._params.world_frame)),
            pose=Pose(position=Point(x=p.x, y=p.y, z=0.0),
                      orientation=Quaternion(x=qx, y=qy, z=qz, w=qw)),
        )
        self._pose_pub.publish(out)
        self._stats.count_ping_pose(True, self._poses.at(stamp_seconds(header.stamp)).age)

    def _skip(self, reason: PingStatus, detail: str) -> None:
        self._stats.count_skip(reason, detail)
        self.get_logger().warning(
            f"ping skipped, {reason}: {detail}", throttle_duration_sec=5.0
        )

    def _on_altitude(self, msg: object) -> None:
        arrival = self.get_clock().now().nanoseconds * 1e-9
        stamp, altitude = altitude_sample(msg, self._params.altitude_type, arrival)
        # A sample stamped implausibly far ahead of our clock is refused and counted
        # (core/altitude.py, FUTURE_TOLERANCE): it would shadow every sample after it.
        accepted = self._altitudes.add(stamp, altitude, now=arrival)
        self._stats.count_altitude(accepted)
        if not accepted:
            self.get_logger().warning(
                f"altitude sample refused: stamped {stamp - arrival:.1f} s after its arrival",
                throttle_duration_sec=5.0,
            )

    def _on_pose(self, msg: object) -> None:
        pose_type = str(self._params.pose_type)
        try:
            sample = decode_pose(POSE_TYPES[pose_type], msg)
        except PingFormatError as e:
            self._stats.count_pose(used=False)
            self.get_logger().warning(f"pose ignored: {e}", throttle_duration_sec=5.0)
            return
        if not self._pose_frame.admit(sample.crs):
            self._stats.count_pose(used=False)
            self.get_logger().warning(
                f"pose ignored: frame {sample.crs!r}, not {self._pose_frame.frame!r} as before",
                throttle_duration_sec=5.0)
            return
        arrival = self.get_clock().now().nanoseconds * 1e-9
        stamp = sample.stamp if sample.stamp is not None else arrival
        used = self._poses.add(stamp, sample.x, sample.y, sample.heading_deg, sample.roll_deg,
                               sample.pitch_deg, now=arrival)
        self._stats.count_pose(used)

    def _subscribe_pose(self):
        """The pose subscription, or None when ``pose_topic`` is empty."""
        name = str(self._params.pose_topic)
        if not name:
            return None
        check_topic_name(self, "pose_topic", name)  # ConfigError at start: refusing to start
        return self._subscription(POSE_MESSAGES[str(self._params.pose_type)], name,
                                  self._on_pose, qos=INPUT)

    def _subscribe_altitude(self):
        return self._subscription(ALTITUDE_MESSAGES[self._params.altitude_type],
                                  "altitude", self._on_altitude)

    # -- QoS -----------------------------------------------------------------------------------
    # rclpy applies the qos_overrides parameters to the profile object it is given, in place:
    # every entity gets a fresh profile, or one topic's override would leak into the next.

    def _publisher(self, msg_type: type, name: str):
        qos = _profile(topic(name).qos)
        with _refused_overrides(self.resolve_topic_name(name), "publisher"):
            return self.create_publisher(msg_type, name, qos,
                                         qos_overriding_options=_overridable())

    def _subscription(self, msg_type: type, name: str, callback: Any,
                      qos: QosDefaults | None = None):
        # A topic named by a parameter (pose_topic) is not in ros/interface.py: ``qos`` says.
        profile = _profile(qos if qos is not None else topic(name).qos)
        with _refused_overrides(self.resolve_topic_name(name), "subscription"):
            return self.create_subscription(msg_type, name, callback, profile,
                                            qos_overriding_options=_overridable())

    # -- waterfall -----------------------------------------------------------------------------

    def _push_waterfall(self, header: Header, canonical: np.ndarray) -> None:
        grid = self._pipeline.grid
        waterfall = self._waterfall
        if waterfall is None or grid != self._waterfall_grid or waterfall.width != canonical.size:
            if waterfall is not None:
                self.get_logger().info(
                    f"canonical grid changed to {canonical.size} bins: waterfall restarted"
                )
            if grid is not None and grid != self._waterfall_grid:
                self.get_logger().info(describe_grid(grid))
            waterfall = Waterfall(self._params.waterfall_height, canonical.size)
            self._waterfall, self._waterfall_grid = waterfall, grid
        waterfall.push(canonical, tag=header)
        self._last_header = header

    def _waterfall_loop(self) -> None:
        while True:
            self._waterfall_wanted.wait()
            self._waterfall_wanted.clear()
            if self._stopping:
                return
            try:
                self._publish_waterfall()
            except Exception as e:  # the thread must outlive one bad picture
                self.get_logger().error(f"waterfall not published: {e}",
                                        throttle_duration_sec=5.0)

    def destroy_node(self) -> None:
        """Stop the waterfall thread, then destroy the node."""
        thread: threading.Thread | None = getattr(self, "_waterfall_thread", None)
        if thread is not None:
            self._stopping = True
            self._waterfall_wanted.set()
            thread.join(timeout=5.0)
            del self._waterfall_thread
        super().destroy_node()

    def _publish_waterfall(self) -> None:
        waterfall = self._waterfall
        if waterfall is None or waterfall.version == 0:
            return
        if self._published == (waterfall, waterfall.version):
            return  # nothing new since the last picture
        picture = waterfall.picture()  # the header of its newest row comes with it
        self._waterfall_pub.publish(Image(header=picture.tag, **mono8_image_fields(picture.rows)))
        self._published = (waterfall, picture.version)

    # -- diagnostics ---------------------------------------------------------------------------

    def _publish_diagnostics(self) -> None:
        self._apply_pending()  # also when no ping comes (e.g. a new altitude_type)
        report = self._stats.report()
        status = DiagnosticStatus(
            level=_LEVELS[report.level],
            name=f"{self.get_name()}: canonical transform",
            message=report.message,
            hardware_id=self._last_header.frame_id,
            values=[KeyValue(key=k, value=v) for k, v in report.values.items()]
            + ([KeyValue(key="hint", value=self._stamp_hint)] if self._stamp_hint else []),
        )
        header = Header(stamp=self.get_clock().now().to_msg())
        self._diagnostics_pub.publish(DiagnosticArray(header=header, status=[status]))

    # -- parameters ----------------------------------------------------------------------------

    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        ours = {p.name: p.value for p in changes if p.name in _NAMES}
        if not ours:
            return SetParametersResult(successful=True)
        with self._pending_lock:
            base = self._pending if self._pending is not None else self._params
            try:
                merged = base.replace(**ours)
                if "pose_topic" in ours:  # refused now, never when subscribing
                    check_topic_name(self, "pose_topic", merged.pose_topic)
                if self._samples_per_side:
                    # The grid these parameters give the pings actually arriving must fit.
                    ground_grid_for(merged.config, self._samples_per_side)
            except ConfigError as e:
                return SetParametersResult(successful=False, reason=str(e))
            self._pending = merged
        return SetParametersResult(successful=True)

    def _apply_pending(self) -> None:
        with self._pending_lock:
            new, self._pending = self._pending, None
        if new is None:
            return
        old, self._params = self._params, new
        before, after = old.as_dict(), new.as_dict()
        if any(before[name] != after[name]
               for name in ("altitude_source", "sonar_bridge_time", *_TRANSFORM_FIELDS)):
            # A new pipeline fixes its grid on the next ping (_push_waterfall restarts the
            # waterfall if that grid differs) and starts its sonar estimator afresh.
            self._pipeline = PingPipeline(new, fixed_slant_resolution=True, live=True)
        if new.max_altitude_age != old.max_altitude_age:
            self._altitudes.max_age = new.max_altitude_age
        self._pipeline.use_attitude = new.use_attitude
        self._pipeline.calibrate = new.sonar_calibration  # read by each decision (core.pipeline)
        self._poses.max_age = new.max_pose_age
        if (new.pose_topic, new.pose_type) != (old.pose_topic, old.pose_type):
            if self._pose_sub is not None:
                self.destroy_subscription(self._pose_sub)
            self._poses.clear()  # poses of the old source must not mix with the new
            self._pose_frame.clear()
            self._pose_sub = self._resubscribe(old, ("pose_topic", "pose_type"),
                                               self._subscribe_pose)
        if new.altitude_type != old.altitude_type:
            self.destroy_subscription(self._altitude_sub)
            self._altitudes.clear()  # samples of the old source must not mix with the new
            self._altitude_sub = self._resubscribe(old, ("altitude_type",),
                                                   self._subscribe_altitude)
        if new.waterfall_height != old.waterfall_height and self._waterfall is not None:
            self._waterfall = self._waterfall.resized(new.waterfall_height)
        if new.waterfall_rate != old.waterfall_rate:
            self._waterfall_timer.timer_period_ns = int(1e9 / new.waterfall_rate)
        after = self._params.as_dict()  # _resubscribe may have kept old values
        changed = ", ".join(f"{k}={after[k]!r}" for k in after if after[k] != before[k])
        if changed:
            self.get_logger().info(f"parameters applied: {changed}")

    def _resubscribe(self, old: Parameters, names: tuple[str, ...], subscribe: Any) -> Any:
        """``subscribe()`` for the new values of ``names``. When the middleware refuses it
        (what no check can foresee: another type on that topic in this process, say), the old
        values' subscription again, the parameters set back to them, and an error logged: a
        change the node accepted never kills it (docs/spec.md section 3)."""
        try:
            return subscribe()
        except Exception as e:  # rclpy's RCLError, a QoS override of the new topic, ...
            was = {n: old.as_dict()[n] for n in names}
            tried = ", ".join(f"{n}={self._params.as_dict()[n]!r}" for n in names)
            self._params = self._params.replace(**was)
            self.get_logger().error(
                f"{tried} could not be applied ({str(e).splitlines()[0]}): kept "
                + ", ".join(f"{n}={v!r}" for n, v in was.items()))
            self.set_parameters([Parameter(n, value=v) for n, v in was.items()])
            return subscribe()


#: rclpy's with_default_policies() declares history, depth and reliability only: a durability
#: override would be silently ignored. These are the policies docs/node.md lists.
_POLICY_KINDS = tuple(QoSPolicyKind[p.upper()] for p in OVERRIDABLE_POLICIES)


def _check_overrides(qos: QoSProfile) -> SetParametersResult:
    if qos.history == HistoryPolicy.KEEP_LAST and qos.depth < 1:
        return SetParametersResult(successful=False,
                                   reason=f"depth must be >= 1 with keep_last, got {qos.depth}")
    return SetParametersResult(successful=True)


def _overridable() -> QoSOverridingOptions:
    return QoSOverridingOptions(_POLICY_KINDS, callback=_check_overrides)


@contextlib.contextmanager
def _refused_overrides(resolved: str, entity: str) -> Iterator[None]:
    """A bad ``qos_overrides`` value as ConfigError with its reason (the node refuses to start)."""
    try:
        yield
    except (InvalidQosOverridesError, RuntimeError, ParameterException) as e:
        raise ConfigError(f"qos_overrides.{resolved}.{entity}: {e}") from None


def main(args: list[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM; see the module docstring for exit codes.

    ``-h``/``--help`` before any ``--ros-args`` prints the usage (topics, parameters, QoS
    override names) and returns 0 without starting ROS.
    """
    argv = sys.argv[1:] if args is None else list(args)[1:]
    if wants_help(argv):
        print(usage())
        return 0
    rclpy.init(args=args)
    node: SssCanonicalNode | None = None
    try:
        node = SssCanonicalNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ConfigError, ParameterException) as e:
        rclpy.logging.get_logger(NODE_NAME).error(f"refusing to start: {e}")
        return 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
