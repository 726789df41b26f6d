"""The canonical transform of sidescan pings: numpy only, no ROS import.

Everything else in the package (the node, the replayer, the importers and the evaluation
tools) is an adapter around this module.
"""

from sss_canonical_ros.core.config import LAMBERTIAN_LAWS, CanonicalConfig
from sss_canonical_ros.core.geometry import (
    GroundGrid,
    SlantGeometry,
    ground_range,
    make_ground_grid,
)
from sss_canonical_ros.core.intensity import (
    beam_k,
    beam_pattern,
    beam_pattern_at_depression,
    lambertian,
)
from sss_canonical_ros.core.transform import (
    CanonicalTransform,
    Stages,
    canonicalize,
    display_to_sides,
    sides_to_display,
)

__all__ = [
    "LAMBERTIAN_LAWS",
    "CanonicalConfig",
    "CanonicalTransform",
    "GroundGrid",
    "SlantGeometry",
    "Stages",
    "beam_k",
    "beam_pattern",
    "beam_pattern_at_depression",
    "canonicalize",
    "display_to_sides",
    "ground_range",
    "lambertian",
    "make_ground_grid",
    "sides_to_display",
]
