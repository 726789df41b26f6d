"""The CRS of a mosaic: each input's, the one to mosaic in, and positions and headings carried
from one CRS into another (pyproj; docs/spec.md section 6.2).

The CRS is the inputs' (an XTF's UTM zone, a bag's pose frame id). Inputs in different CRSs
are refused with the reason unless the user names the one to use: then every position is
reprojected and every heading turned to the target grid's north.

>>> choose_crs([("a.xtf", "EPSG:32633"), ("b.xtf", "EPSG:32633")])
'EPSG:32633'
>>> choose_crs([("a.xtf", "EPSG:32633"), ("b.xtf", "EPSG:32634")])
Traceback (most recent call last):
...
sss_canonical_ros.mosaic.grid.MosaicError: the inputs are in different CRSs (a.xtf: EPSG:32633; ...
>>> import numpy as np
>>> x, y, h = Reprojection("EPSG:32633", "EPSG:32633")(np.zeros(1), np.zeros(1), np.ones(1))
>>> h.tolist()
[1.0]
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sss_canonical_ros.io.survey import Survey, SurveySource
from sss_canonical_ros.mosaic.grid import MosaicError
from sss_canonical_ros.mosaic.writer import parse_crs

__all__ = ["Reprojection", "choose_crs", "survey_crs"]


@dataclass
class Reprojection:
    """Positions and headings from one CRS into another (pyproj), or as they are."""

    source: str
    target: str
    _transformer: object = None

    def __post_init__(self) -> None:
        if self.source == self.target:
            return
        from pyproj import CRS, Transformer
        from pyproj.exceptions import CRSError

        try:
            src, dst = CRS.from_user_input(self.source), CRS.from_user_input(self.target)
        except CRSError as e:
            raise MosaicError(f"cannot reproject from {self.source!r} to {self.target!r}: "
                              f"{e}") from e
        self._transformer = Transformer.from_crs(src, dst, always_xy=True)

    def __call__(self, x: np.ndarray, y: np.ndarray, heading_deg: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._transformer is None:
            return x, y, heading_deg
        t = self._transformer
        psi = np.radians(heading_deg)
        x2, y2 = t.transform(x, y)  # type: ignore[attr-defined]
        # the heading in the target grid: where a point 10 m ahead goes
        xa, ya = t.transform(x + 10.0 * np.sin(psi), y + 10.0 * np.cos(psi))  # type: ignore[attr-defined]
        heading = np.degrees(np.arctan2(np.asarray(xa) - x2, np.asarray(ya) - y2)) % 360.0
        return np.asarray(x2), np.asarray(y2), heading


def survey_crs(source: SurveySource) -> str:
    """The CRS of one input: read until its first ping with a pose (MosaicError: none)."""
    path = source.path
    with Survey(source) as survey:
        if not survey.has_pose_source:
            raise MosaicError(f"{path}: no pose source (set the pose_topic parameter, e.g. "
                              f"-p pose_topic:=/odom; an XTF carries its navigation)")
        for ping in survey:
            if ping.has_pose:
                return survey.crs
    raise MosaicError(f"{path}: no ping has a pose (pose topic {survey.pose_topic})")


def choose_crs(named: Sequence[tuple[str, str]], given: str | None = None) -> str:
    """The CRS to mosaic in: ``given`` (MosaicError when pyproj does not know it), else the
    one CRS of the ``(input name, CRS)`` (an empty CRS: no pose; MosaicError when they differ,
    naming each input's)."""
    if given:
        if parse_crs(given) is None:
            raise MosaicError(f"--crs {given!r} is not a CRS pyproj knows")
        return given
    distinct = sorted({crs for _, crs in named if crs})
    if len(distinct) > 1:
        which = "; ".join(f"{name}: {crs or '(none)'}" for name, crs in named)
        raise MosaicError(f"the inputs are in different CRSs ({which}); say which to mosaic "
                          f"in with --crs")
    return distinct[0] if distinct else ""
