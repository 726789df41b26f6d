"""Pictures of sidescan data: robust display scaling to mono8, and PNG files that never clobber.

Display scaling maps the ``low``-th..``high``-th percentile of the finite values to 0..255
(2nd..98th by default, so a few saturated targets or a dark nadir do not wash out the picture);
NaN (no data) is drawn as 0. Used by the node's waterfall, the replayer's ``--png`` and figures.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sss_canonical_ros.errors import SssCanonicalError

__all__ = ["display_limits", "to_mono8", "write_png"]


def display_limits(values: np.ndarray, low: float = 2.0, high: float = 98.0) -> tuple[float, float]:
    """The ``low``/``high`` percentiles of the finite values, or (0, 1) when there are none."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return 0.0, 1.0
    lo, hi = np.percentile(finite, [low, high])
    if not hi > lo:
        hi = lo + 1.0
    return float(lo), float(hi)


def to_mono8(
    values: np.ndarray,
    low: float = 2.0,
    high: float = 98.0,
    limits: tuple[float, float] | None = None,
) -> np.ndarray:
    """Any-shape float array -> uint8 of the same shape, percentile-scaled, NaN as 0."""
    values = np.asarray(values, dtype=np.float64)
    lo, hi = limits if limits is not None else display_limits(values, low, high)
    with np.errstate(invalid="ignore"):
        scaled = (values - lo) * (255.0 / (hi - lo))
    scaled = np.nan_to_num(scaled, nan=0.0, posinf=255.0, neginf=0.0)
    return np.clip(scaled, 0.0, 255.0).astype(np.uint8)


def write_png(path: str | Path, image: np.ndarray, overwrite: bool = False) -> Path:
    """Write a ``(rows, cols)`` uint8 or ``(rows, cols, 3)`` uint8 picture; refuse to overwrite."""
    from PIL import Image  # Pillow is needed only for pictures

    path = Path(path)
    if path.exists() and not overwrite:
        raise SssCanonicalError(f"{path} exists; refusing to overwrite it (use --overwrite)")
    image = np.ascontiguousarray(image, dtype=np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(path)
    return path
