"""The frame id a canonical ping's pose goes out in: a TF frame name, never a CRS string.

A pose keeps its position in the frame it came in (docs/spec.md section 6.1). That frame is
named by a TF frame id when the poses come from a topic or a bag (``map``, ``odom``): the
canonical poses carry it unchanged. An XTF's navigation has no TF frame (its positions are
UTM, ``EPSG:326zz``, or the file's own projected metres), and a bag may name its frame by a CRS
(``EPSG:32619``, which ``import-xtf`` and the simulator write): those poses go out in
``world_frame`` (default ``map``), and the CRS itself is kept where a CRS belongs, the NPZ's
``crs`` and the bag's metadata.

>>> pose_frame_id("odom", "map"), pose_frame_id("EPSG:32619", "map")
('odom', 'map')
>>> pose_frame_id("xtf", "utm", from_navigation=True)
'utm'
"""

from __future__ import annotations

import re

from sss_canonical_ros.core.parameters import TF_FRAME_NAME

__all__ = ["is_tf_frame", "pose_frame_id"]


def is_tf_frame(name: str) -> bool:
    """Whether ``name`` is a TF frame name (``map``, ``auv/odom``; not ``EPSG:32619``)."""
    return re.fullmatch(TF_FRAME_NAME, name) is not None


def pose_frame_id(crs: str, world_frame: str, *, from_navigation: bool = False) -> str:
    """The frame id for poses whose positions are in ``crs`` (the poses' frame or CRS):
    ``crs`` itself when it is a TF frame name from a topic or bag, else ``world_frame``.
    ``from_navigation``: the poses are an XTF's navigation records (never a TF frame)."""
    if from_navigation or not is_tf_frame(crs):
        return world_frame
    return crs
