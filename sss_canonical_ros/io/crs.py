"""Coordinate reference systems by name: what pyproj/rasterio know, and what is only a frame id.

A pose's frame id is its CRS (docs/spec.md section 6.1): ``EPSG:32633`` names one, ``map`` or
``xtf`` (projected XTF coordinates of an unknown projection) do not.

>>> parse_crs("EPSG:32633").to_epsg(), parse_crs("map"), parse_crs("")
(32633, None, None)
"""

from __future__ import annotations

from typing import Any

__all__ = ["parse_crs"]


def parse_crs(crs: str) -> Any:
    """``rasterio.crs.CRS`` of ``crs``, or None when it is empty or a local frame id."""
    from rasterio.crs import CRS
    from rasterio.errors import CRSError

    if not crs:
        return None
    try:
        return CRS.from_user_input(crs)
    except (CRSError, ValueError):
        return None
