"""Canonical rows as ``sensor_msgs/msg/PointCloud2`` fields (docs/spec.md section 3), ROS-free.

The cloud of a canonical ping is in the sonar's frame (the ping's header ``frame_id``), REP 103
axes: ``x`` forward, ``y`` to port, ``z`` up. Each finite bin is one point at its ground
position on the flat seafloor of docs/spec.md section 1: ``x = 0`` (the ping's own line),
``y`` = the bin centre's signed across-track ground range, port positive (the negative of
``GroundGrid.display_offsets``), ``z = -altitude`` (the seafloor below the transducer, so that
RViz draws the swath where the seafloor is), and its canonical value as ``intensity``. All four
fields are FLOAT32, little-endian, 16 bytes a point; bins with no data (nadir, beyond range)
are left out, so the cloud is dense and its width varies from ping to ping.

>>> import numpy as np
>>> from sss_canonical_ros.core.geometry import GroundGrid
>>> grid = GroundGrid(n_bins=2, resolution=1.0)          # port 1.5, 0.5 m; starboard 0.5, 1.5 m
>>> row = np.array([0.25, np.nan, 2.0, 4.0], np.float32)
>>> f = cloud_fields(row, port_positive_offsets(grid), altitude=10.0)
>>> f["width"], f["point_step"], [name for name, *_ in POINT_FIELDS]
(3, 16, ['x', 'y', 'z', 'intensity'])
>>> np.frombuffer(f["data"], "<f4").reshape(-1, 4).tolist()
[[0.0, 1.5, -10.0, 0.25], [0.0, -0.5, -10.0, 2.0], [0.0, -1.5, -10.0, 4.0]]
"""

from __future__ import annotations

import numpy as np

from sss_canonical_ros.core.geometry import GroundGrid

__all__ = ["FLOAT32", "POINT_FIELDS", "POINT_STEP", "cloud_fields", "port_positive_offsets"]

#: ``sensor_msgs/msg/PointField.FLOAT32``.
FLOAT32 = 7
#: ``(name, byte offset, datatype, count)`` of each field of a point.
POINT_FIELDS: tuple[tuple[str, int, int, int], ...] = (
    ("x", 0, FLOAT32, 1), ("y", 4, FLOAT32, 1), ("z", 8, FLOAT32, 1),
    ("intensity", 12, FLOAT32, 1),
)
#: Bytes per point.
POINT_STEP = 16


def port_positive_offsets(grid: GroundGrid) -> np.ndarray:
    """``(2m,)`` float32 across-track ground range of every bin of a canonical row, port
    positive (REP 103 ``y``), in display order: the negative of ``grid.display_offsets``."""
    return (-grid.display_offsets).astype(np.float32)


def cloud_fields(row: np.ndarray, offsets: np.ndarray, altitude: float) -> dict[str, object]:
    """The PointCloud2 fields (less the header and the point layout, :data:`POINT_FIELDS`,
    which the caller turns into its PointField messages once) of a canonical row ``(2m,)``.

    ``offsets`` is :func:`port_positive_offsets` of the row's grid, ``altitude`` the ping's (m).
    """
    row = np.asarray(row, dtype=np.float32).reshape(-1)
    if row.shape != offsets.shape:
        raise ValueError(f"a canonical row of {row.shape[0]} bins needs as many offsets, "
                         f"got {offsets.shape[0]}")
    finite = np.isfinite(row)
    points = np.empty((int(np.count_nonzero(finite)), 4), dtype="<f4")
    points[:, 0] = 0.0
    points[:, 1] = offsets[finite]
    points[:, 2] = -float(altitude)
    points[:, 3] = row[finite]
    return {
        "height": 1,
        "width": points.shape[0],
        "is_bigendian": False,
        "point_step": POINT_STEP,
        "row_step": POINT_STEP * points.shape[0],
        "data": points.tobytes(),
        "is_dense": True,
    }
