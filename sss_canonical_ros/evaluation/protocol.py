"""How patches are prepared and scored: the authors' protocol, or this package's earlier variant.

``Protocol.PAPER`` (the default) follows the authors' evaluation scripts
(``desc_gen_script.py`` and ``patch_gen_scripts.py`` in luxiya01/SSS-Canonical-Representation):

- **8 bits.** Each patch is clipped at ``clip`` times its mean (2.1 for canonical patches, 3 for
  raw ones; the mean of its finite pixels, non-finite pixels then count as 0), then min-max
  scaled to 0..255 and truncated to ``uint8`` (``cv2.normalize(..., NORM_MINMAX)`` then
  ``astype("uint8")``).
- **Descriptors** (SIFT, ORB with ``edgeThreshold=0``) are computed on those 8-bit images at the
  annotated keypoints with keypoint size 16 px; matches pass Lowe's ratio test at 0.8.
- **Histogram distances** are OpenCV's ``HISTCMP_CHISQR_ALT`` and ``HISTCMP_KL_DIV`` on
  256-bin count histograms of the 8-bit images over OpenCV's range ``[0, 255)`` (so value 255
  is left out, as ``cv2.calcHist(..., [256], [0, 255])`` does). The authors pass the 2-D image
  itself where OpenCV expects a list of images, and OpenCV then histograms the patch's *first
  row* only; that is what the paper's Table II figures measure (``HistogramPixels.FIRST_ROW``,
  on demand). The default, ``HistogramPixels.PATCH``, takes every pixel and normalises the
  counts to sum 1: what a histogram distance between two patches means (KL divergence is
  defined between distributions; counts grow with the patch's pixel count, which differs
  between a raw and a canonical patch of one seafloor).
- **Correlation** is the paper's normalised correlation of the patches' own values, of the two
  images *as stored*, cropped to their common width (the authors' ``correlation(patch)``:
  patch 2 is turned only for the descriptors), ``CorrelationPatches.AS_STORED``;
  ``CorrelationPatches.TURNED`` correlates patch 2 after the turn instead.

``Protocol.LEGACY`` is the variant this package used before: each patch scaled to 8 bits on its
own between its 2nd and 98th percentiles (``render.mono8.to_mono8``), descriptors with keypoint
size 31 px, chi-square / KL on 64-bin histograms normalised to sum 1, over ``0..p99`` of
both patches' values (``metrics.intensity_histograms``), and the correlation of the turned
patches.

Both protocols first bring the two patches to one orientation (``evaluation.orientation``) for
the descriptors and the histograms.

>>> import numpy as np
>>> to_8bit(np.array([[0.0, 1.0], [2.0, 9.0]]), clip=2.0).tolist()   # mean 3, clipped at 6
[[0, 42], [85, 255]]
"""

from __future__ import annotations

import enum

import numpy as np

__all__ = [
    "CLIP_CANONICAL",
    "CLIP_RAW",
    "PAPER_HISTOGRAM_BINS",
    "PAPER_KEYPOINT_SIZE",
    "CorrelationPatches",
    "HistogramPixels",
    "Protocol",
    "to_8bit",
]

#: The authors' clip factors (times the patch mean) before the 8-bit scaling.
CLIP_CANONICAL = 2.1
CLIP_RAW = 3.0
#: The authors' keypoint size (px) and histogram bins.
PAPER_KEYPOINT_SIZE = 16.0
PAPER_HISTOGRAM_BINS = 256


class Protocol(enum.Enum):
    """Which evaluation protocol (module docstring)."""

    PAPER = "paper"
    LEGACY = "legacy"


class HistogramPixels(enum.Enum):
    """Which pixels of an 8-bit patch the paper protocol's histograms count."""

    FIRST_ROW = "first-row"
    PATCH = "patch"


class CorrelationPatches(enum.Enum):
    """Which two images the correlation compares: as stored, or patch 2 turned to patch 1."""

    AS_STORED = "as-stored"
    TURNED = "turned"


def to_8bit(image: np.ndarray, clip: float) -> np.ndarray:
    """The authors' 8-bit image of a patch: clipped at ``clip`` x mean, min-max, truncated."""
    v = np.asarray(image, dtype=np.float64)
    finite = np.isfinite(v)
    v = np.where(finite, v, 0.0)
    mean = float(v[finite].mean()) if finite.any() else 0.0
    v = np.clip(v, 0.0, clip * mean) if mean > 0 else np.clip(v, 0.0, None)
    lo, hi = float(v.min()), float(v.max())
    if hi <= lo:
        return np.zeros(v.shape, dtype=np.uint8)
    scale = 255.0 / (hi - lo)  # as cv2.normalize: src * scale + shift
    return (v * scale + (0.0 - lo * scale)).astype(np.uint8)
