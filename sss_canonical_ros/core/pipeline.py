"""The one place that decides, per ping, what the transform needs: its slant resolution, its
altitude, and the transform that serves it (docs/spec.md section 3, "Altitude at a ping").

Every adapter feeds its pings through a :class:`PingPipeline`: the live node, replay, and the
commands that read a survey (evenness, sonar-altitude, figures, map-keypoints). So a ping gets
the same altitude whichever of them reads it.

Per ping, in order:

1. **Slant resolution.** The ``slant_resolution`` parameter when the user gave it, else the
   one the input carries (XTF, Sidescan, RawSonarImage), else the parameter's default.
2. **Altitude** under ``altitude_source``: the topic's association (an
   :class:`~sss_canonical_ros.core.altitude.AltitudeLookup`, made by the adapter from its
   :class:`~sss_canonical_ros.core.altitude.AltitudeBuffer`), the sonar's own first-return
   estimate (:class:`~sss_canonical_ros.core.bottom.SonarAltitudeEstimator`, one per slant
   resolution, fed every ping in order so it is warm when needed; with the pose's pitch, else
   the one the input records, :func:`~sss_canonical_ros.core.pose.pitch_for_altitude`), or
   the topic's with the sonar's where the topic has none. A live
   pipeline (the node) predicts the sonar's altitude over a failed pick from the picks before
   it (core.altitude_bridge); offline readers bridge it after the decision, with the picks
   after the gap too (io.survey).
3. **Pose** (docs/spec.md section 6.1): the adapter's
   :class:`~sss_canonical_ros.core.pose.PoseLookup` at the ping's stamp (from its
   :class:`~sss_canonical_ros.core.pose.PoseBuffer`, fed the samples the run's
   :class:`~sss_canonical_ros.core.pose.PoseFrame` admits, or the XTF ping's own record). A ping
   without a pose is still transformed; ``PingDecision.pose_reason`` says why it has none.
   The **roll** the beam pattern uses is the pose's when ``use_attitude`` is on and the pose
   has an orientation, else 0 (level).
4. **Transform.** One :class:`~sss_canonical_ros.core.transform.CanonicalTransform` per slant
   resolution, all on the one ground grid the first ping fixes (:class:`TransformSet`), so
   every canonical row of a run has the same width.

No ROS import; the pipeline keeps no message and does no I/O.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from sss_canonical_ros.core.altitude import AltitudeLookup
from sss_canonical_ros.core.altitude_bridge import (
    AltitudePredictor,
    bridge_anchor,
    wants_bridge,
)
from sss_canonical_ros.core.bottom import (
    AltitudeChoice,
    SonarAltitude,
    SonarAltitudeEstimator,
    select_altitude,
)
from sss_canonical_ros.core.config import CanonicalConfig
from sss_canonical_ros.core.enums import AltitudeSource, PingStatus, PoseStatus
from sss_canonical_ros.core.geometry import GroundGrid
from sss_canonical_ros.core.parameters import Parameters
from sss_canonical_ros.core.pose import NAN_POSE, NO_POSE, Pose, PoseLookup, pitch_for_altitude
from sss_canonical_ros.core.transform import CanonicalTransform

__all__ = ["PingDecision", "PingPipeline", "TransformSet"]


@dataclass(frozen=True)
class PingDecision:
    """What the pipeline decided for one ping.

    ``altitude`` (m) is NaN unless ``reason`` is ``ok``; otherwise ``reason`` says why the ping
    is skipped (``no_altitude``, ``stale_altitude``, ``invalid_altitude``,
    ``no_sonar_altitude``). ``source`` says where the altitude came from (or was last looked
    for). ``topic_altitude`` is the topic's own answer (NaN where it had none), ``sonar`` the
    estimator's when it ran, and ``slant_resolution`` (m) the one the ping is transformed with.
    ``pose`` is the ping's pose (NaN fields unless ``pose_reason`` is ``ok``; ``no_pose`` or
    ``stale_pose`` otherwise) and ``roll_deg`` the roll its beam pattern takes (0: level).
    ``bridged``: the sonar's pick failed and the altitude was predicted from the picks before
    it (a live pipeline's, core.altitude_bridge).
    """

    altitude: float
    reason: PingStatus
    source: AltitudeSource
    slant_resolution: float
    topic_altitude: float = math.nan
    sonar: SonarAltitude | None = None
    slant_resolution_from: str = "parameter"
    pose: Pose = NAN_POSE
    pose_reason: PoseStatus = NO_POSE
    roll_deg: float = 0.0
    bridged: bool = False  # the altitude bridges a failed pick (core.altitude_bridge)

    @property
    def ok(self) -> bool:
        """True when the ping has an altitude and can be transformed."""
        return self.reason == PingStatus.OK

    @property
    def has_pose(self) -> bool:
        """True when the ping has a pose (its position at least)."""
        return self.pose_reason == PoseStatus.OK


class TransformSet:
    """One transform per slant resolution, all on one ground grid (fixed by the first ping).

    >>> from sss_canonical_ros.core import CanonicalConfig
    >>> ts = TransformSet(CanonicalConfig(slant_resolution=0.05, ground_resolution=0.1))
    >>> a = ts(np.ones((1, 400)), np.array([5.0]), 0.05)   # grid fixed: 10 m per side
    >>> b = ts(np.ones((1, 400)), np.array([5.0]), 0.04)   # another range, the same grid
    >>> a.shape == b.shape == (1, 200), ts.grid.n_bins
    (True, 100)
    """

    def __init__(self, config: CanonicalConfig, grid: GroundGrid | None = None) -> None:
        self.config = config
        self._transforms: dict[float, CanonicalTransform] = {}
        self._grid = grid

    @property
    def grid(self) -> GroundGrid | None:
        """The run's ground grid, or None before the first ping has fixed it."""
        return self._grid

    def transform(self, slant_resolution: float) -> CanonicalTransform:
        """The transform for pings of ``slant_resolution`` (m), on the run's grid."""
        t = self._transforms.get(slant_resolution)
        if t is None:
            config = self.config
            if slant_resolution != config.slant_resolution:
                config = config.replace(slant_resolution=slant_resolution)
            t = self._transforms[slant_resolution] = CanonicalTransform(config, grid=self._grid)
        return t

    def grid_for(self, n_samples: int, slant_resolution: float) -> GroundGrid:
        """The run's grid, fixing it from a first ping of ``n_samples`` per side if need be."""
        if self._grid is None:
            self._grid = self.transform(slant_resolution).grid_for(n_samples)
        return self._grid

    def __call__(self, rows: np.ndarray, altitudes: np.ndarray,
                 slant_resolution: float, rolls: np.ndarray | float | None = None
                 ) -> np.ndarray:
        """``(N, 2n)`` rows of one slant resolution, ``(N,)`` altitudes and rolls (deg; None:
        level) -> ``(N, 2m)``."""
        rows = np.asarray(rows)
        self.grid_for(rows.shape[-1] // 2, slant_resolution)
        return self.transform(slant_resolution)(rows, altitudes, rolls)


class PingPipeline:
    """Per ping: slant resolution, altitude and transform; see the module docstring.

    Args:
        parameters: node parameters as given (checked here; defaults fill the rest), or a
            checked :class:`~sss_canonical_ros.core.parameters.Parameters`.
        fixed_slant_resolution: the ``slant_resolution`` parameter wins over what an input
            carries. Default: True when ``parameters`` names it.
        live: predict the sonar's altitude over failed picks from the picks before them
            (``sonar_bridge_time``, core.altitude_bridge.AltitudePredictor): the node. Offline
            readers bridge with the picks after the gap too (io.survey).

    Feed pings in their order (the sonar estimator and an adaptive law learn across pings).

    >>> pipe = PingPipeline({"altitude_source": "topic", "slant_resolution": 0.05})
    >>> d = pipe.decide(np.ones(400), AltitudeLookup(5.0, PingStatus.OK, 0.0))
    >>> d.ok, d.altitude, str(d.source), d.slant_resolution
    (True, 5.0, 'topic', 0.05)
    >>> pipe.canonicalize(np.ones((1, 400)), np.array([d.altitude]), d.slant_resolution).shape
    (1, 400)
    """

    def __init__(self, parameters: Mapping[str, object] | Parameters | None = None, *,
                 fixed_slant_resolution: bool | None = None, live: bool = False) -> None:
        if isinstance(parameters, Parameters):
            self.parameters = parameters
            given: Mapping[str, object] = parameters.as_dict()
        else:
            given = dict(parameters or {})
            self.parameters = Parameters.from_mapping(given)
        self.config = self.parameters.config
        self.altitude_source = self.parameters.altitude_source
        if fixed_slant_resolution is None:
            fixed_slant_resolution = "slant_resolution" in given
        self.fixed_slant_resolution = bool(fixed_slant_resolution)
        self.transforms = TransformSet(self.config)
        self._estimators: dict[float, SonarAltitudeEstimator] = {}
        self.use_attitude = self.parameters.use_attitude
        self.calibrate = bool(self.parameters.sonar_calibration)
        bridge = self.parameters.sonar_bridge_time
        self.predictor = AltitudePredictor(bridge) if live and bridge > 0 else None

    @property
    def grid(self) -> GroundGrid | None:
        """The run's ground grid, once the first ping has fixed it."""
        return self.transforms.grid

    def slant_resolution(self, carried: float | None) -> float:
        """The slant resolution (m) of a ping whose input carries ``carried`` (None: none)."""
        if carried is None or self.fixed_slant_resolution:
            return self.config.slant_resolution
        return float(carried)

    def slant_resolution_from(self, carried: float | None) -> str:
        """Where :meth:`slant_resolution` takes its value: parameter, input or default."""
        if self.fixed_slant_resolution:
            return "parameter"
        return "default" if carried is None else "input"

    def config_for(self, slant_resolution: float) -> CanonicalConfig:
        """The transform's configuration for pings of ``slant_resolution`` (m)."""
        return self.transforms.transform(slant_resolution).config

    def sonar_estimator(self, slant_resolution: float) -> SonarAltitudeEstimator:
        """The sonar altitude estimator for pings of ``slant_resolution`` (one per range)."""
        est = self._estimators.get(slant_resolution)
        if est is None:
            est = SonarAltitudeEstimator(self.config_for(slant_resolution))
            self._estimators[slant_resolution] = est
        return est

    def decide(self, row: np.ndarray, topic: AltitudeLookup | None, *,
               slant_resolution: float | None = None, pitch_deg: float = 0.0,
               pose: PoseLookup | None = None, stamp: float = math.nan) -> PingDecision:
        """The decision for one ping ``(2n,)`` (display order), in stream order.

        ``topic`` is the altitude topic's answer at the ping's stamp (None: the input has no
        altitude topic); ``slant_resolution`` what the input carries (None: nothing);
        ``pitch_deg`` the pitch the input records with the ping itself (an XTF record; 0:
        level), used by the sonar's altitude where the pose has none; ``pose`` the pose
        source's answer at the ping's stamp (None: the input has no pose source);
        ``stamp`` the ping's stamp, s (a live pipeline's bridge needs it).
        """
        dr = self.slant_resolution(slant_resolution)
        source = self.altitude_source
        lookup = topic if topic is not None else AltitudeLookup(
            math.nan, PingStatus.NO_ALTITUDE, math.nan)
        topic_altitude = lookup.altitude if lookup.ok else math.nan
        sonar = None
        if source is not AltitudeSource.TOPIC:
            estimator = self.sonar_estimator(dr)
            sonar = estimator(row, pitch_for_altitude(pose, pitch_deg))
            if source is AltitudeSource.TOPIC_THEN_SONAR and lookup.ok and self.calibrate:
                estimator.calibrate(lookup.altitude)  # core.bottom: the recorded altitude
        choice = select_altitude(source, lookup, sonar)
        bridged = False
        if self.predictor is not None and sonar is not None and math.isfinite(stamp):
            self.predictor.add(stamp, bridge_anchor(sonar))
            if wants_bridge(sonar, choice.reason, choice.source):
                predicted = self.predictor.predict(stamp)
                if math.isfinite(predicted):
                    choice = AltitudeChoice(predicted, PingStatus.OK, AltitudeSource.SONAR)
                    bridged = True
        if pose is None or not pose.ok:
            ping_pose, pose_reason, roll = NAN_POSE, (pose.reason if pose else NO_POSE), 0.0
        else:
            ping_pose, pose_reason = pose.pose, pose.reason
            roll = ping_pose.roll_deg if self.use_attitude and ping_pose.has_attitude else 0.0
        return PingDecision(choice.altitude, choice.reason, choice.source, dr,
                            topic_altitude, sonar, self.slant_resolution_from(slant_resolution),
                            ping_pose, pose_reason, roll, bridged)

    def canonicalize(self, rows: np.ndarray, altitudes: np.ndarray,
                     slant_resolution: float, rolls: np.ndarray | float | None = None,
                     ) -> np.ndarray:
        """Rows ``(N, 2n)`` or ``(2n,)`` of one slant resolution with their altitudes and the
        rolls their decisions chose (``PingDecision.roll_deg``; None: level) -> the canonical
        rows on the run's grid (float32, ``(N, 2m)`` or ``(2m,)``)."""
        rows = np.asarray(rows)
        if rows.ndim == 1:
            row: np.ndarray = self.transforms(rows[np.newaxis], np.atleast_1d(altitudes),
                                              slant_resolution, rolls)[0]
            return row
        return self.transforms(rows, altitudes, slant_resolution, rolls)
