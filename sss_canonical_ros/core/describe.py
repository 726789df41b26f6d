"""The configuration a run uses, in words: what the node logs at start (docs/spec.md section 3).

A user who mistyped a parameter, or whose file did not apply, reads here what the node really
runs with: the law, where the altitude comes from, the grid, the pose. ROS-free, so the node
only logs it.

>>> from sss_canonical_ros.core.parameters import Parameters
>>> text = describe_parameters(Parameters.from_mapping({"lambertian_law": "cos2",
...                                                     "altitude_source": "topic"}))
>>> for part in text.split("; "):
...     print(part)
law cos2, beam pattern of 60 deg at 30 deg depression, nadir below 30 deg dropped
altitude from the altitude topic (float32, held up to 1 s)
grid 0.05 m bins out to the first ping's slant range, slant resolution 0.03 m from 0 m
pose none
cloud on
>>> from sss_canonical_ros.core.geometry import GroundGrid
>>> describe_grid(GroundGrid(n_bins=2460, resolution=0.05))
'canonical grid fixed: 2 x 2460 bins of 0.05 m, 0 to 123 m per side'
"""

from __future__ import annotations

from sss_canonical_ros.core.enums import AltitudeSource, Law
from sss_canonical_ros.core.geometry import GroundGrid
from sss_canonical_ros.core.parameters import Parameters

__all__ = ["describe_grid", "describe_parameters"]


def _law(p: Parameters) -> str:
    law = f"law {p.lambertian_law}"
    if p.lambertian_law is Law.ADAPTIVE:
        law += f" (learnt over {p.adaptive_window} pings)"
    beam = (f"beam pattern of {p.beam_width_deg:g} deg at {p.depression_deg:g} deg depression"
            if p.beam_correction else "no beam correction")
    return f"{law}, {beam}, nadir below {p.nadir_angle_deg:g} deg dropped"


def _altitude(p: Parameters) -> str:
    topic = f"the altitude topic ({p.altitude_type}, held up to {p.max_altitude_age:g} s)"
    sonar = "the sonar's first seafloor return"
    if p.altitude_source is AltitudeSource.TOPIC:
        return f"altitude from {topic}"
    if p.altitude_source is AltitudeSource.SONAR:
        return f"altitude from {sonar}"
    learnt = ", calibrated against the topic" if p.sonar_calibration else ""
    return f"altitude from {topic}, else {sonar}{learnt}"


def _grid(p: Parameters) -> str:
    reach = (f"out to {p.max_ground_range:g} m" if p.max_ground_range > 0
             else "out to the first ping's slant range")
    return (f"grid {p.ground_resolution:g} m bins {reach}, slant resolution "
            f"{p.slant_resolution:g} m from {p.first_sample_range:g} m")


def _pose(p: Parameters) -> str:
    if not p.pose_topic:
        return "pose none"
    roll = ", its roll in the beam pattern" if p.use_attitude else ""
    return (f"pose from {p.pose_topic} ({p.pose_type}, held up to {p.max_pose_age:g} s{roll}, "
            f"frame {p.world_frame} where the poses have no TF frame)")


def describe_parameters(p: Parameters) -> str:
    """One line, parts joined by ``"; "``: the law and beam, the altitude, the grid, the pose,
    the cloud."""
    return "; ".join([_law(p), _altitude(p), _grid(p), _pose(p),
                      f"cloud {'on' if p.publish_cloud else 'off'}"])


def describe_grid(grid: GroundGrid) -> str:
    """One line: the grid a first ping fixed."""
    return (f"canonical grid fixed: 2 x {grid.n_bins} bins of {grid.resolution:g} m, "
            f"0 to {grid.max_ground_range:g} m per side")
