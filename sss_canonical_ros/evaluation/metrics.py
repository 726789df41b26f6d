"""The paper's patch-similarity metrics: normalised correlation and two histogram distances.

- :func:`correlation` is the paper's Eq. (normalised correlation) exactly, with no mean
  subtraction: ``R = sum(F G) / sqrt(sum(F^2) sum(G^2))``; non-finite pixels count as 0.
- :func:`common_width_correlation` is the authors' ``correlation(patch)``: the two images
  cropped to their common width (and height) first, then :func:`correlation`.
- The histograms of a pair share one range: ``HISTOGRAM_BINS`` (64) equal bins from 0 to the
  99th percentile of the two patches' finite pixels together (values beyond go to the end
  bins; non-finite pixels are left out), each normalised to sum 1.
- :func:`chi_square` is ``2 * sum((H1 - H2)^2 / (H1 + H2))`` over bins where ``H1 + H2 > 0``.
- :func:`kl_divergence` is ``sum(H1 * log((H1 + eps) / (H2 + eps)))`` with
  ``eps = KL_EPSILON`` (1e-10), so an empty bin of ``H2`` gives a large finite term.

The paper protocol's distances (``evaluation.protocol``) are OpenCV's, on count histograms of
8-bit images; they are written here in numpy so that they need no OpenCV, and the tests check
them against ``cv2.compareHist``:

- :func:`opencv_histogram`: ``cv2.calcHist`` with 256 bins over ``[0, 255)``: value ``v`` goes
  to bin ``floor(v * 256 / 255)``, 255 is left out.
- :func:`chi_square_alt`: ``HISTCMP_CHISQR_ALT``, ``2 sum (H1 - H2)^2 / (H1 + H2)`` over bins
  where ``H1 + H2 > 0``.
- :func:`kl_div_opencv`: ``HISTCMP_KL_DIV``, ``sum H1 log(H1 / H2)`` over bins where ``H1 > 0``,
  an empty ``H2`` bin taken as 1e-10.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "OPENCV_EMPTY",
    "chi_square_alt",
    "kl_div_opencv",
    "opencv_histogram",
    "HISTOGRAM_BINS",
    "HISTOGRAM_PERCENTILE",
    "KL_EPSILON",
    "chi_square",
    "common_width_correlation",
    "correlation",
    "histogram_range",
    "intensity_histograms",
    "kl_divergence",
]

HISTOGRAM_BINS = 64
HISTOGRAM_PERCENTILE = 99.0
KL_EPSILON = 1e-10
#: What OpenCV's KL divergence puts in place of an empty bin of the second histogram.
OPENCV_EMPTY = 1e-10


def correlation(f: np.ndarray, g: np.ndarray) -> float:
    """The paper's normalised correlation of two equal-shape patches; NaN if one is all 0."""
    f = np.nan_to_num(np.asarray(f, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    g = np.nan_to_num(np.asarray(g, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    if f.shape != g.shape:
        raise ValueError(f"patches must have one shape, got {f.shape} and {g.shape}")
    denom = math.sqrt(float(np.sum(f * f)) * float(np.sum(g * g)))
    return float(np.sum(f * g)) / denom if denom > 0 else math.nan


def common_width_correlation(f: np.ndarray, g: np.ndarray) -> float:
    """:func:`correlation` of two 2-D patches cropped to their common width, as the authors'
    ``correlation(patch)`` does with patches of different widths (their heights always agree;
    here a taller one is cropped likewise rather than refused).

    >>> round(common_width_correlation(np.ones((2, 3)), np.ones((2, 5))), 6)
    1.0
    """
    f, g = np.asarray(f), np.asarray(g)
    if f.ndim != 2 or g.ndim != 2:
        raise ValueError(f"patches must be 2-D, got {f.shape} and {g.shape}")
    rows, cols = min(f.shape[0], g.shape[0]), min(f.shape[1], g.shape[1])
    return correlation(f[:rows, :cols], g[:rows, :cols])


def histogram_range(f: np.ndarray, g: np.ndarray) -> tuple[float, float]:
    """``(0, p99)`` of the finite pixels of both patches (``(0, 1)`` when they are all 0)."""
    both = np.concatenate([np.ravel(f), np.ravel(g)]).astype(np.float64)
    both = both[np.isfinite(both)]
    hi = float(np.percentile(both, HISTOGRAM_PERCENTILE)) if both.size else 0.0
    return 0.0, hi if hi > 0 else 1.0


def intensity_histograms(
    f: np.ndarray,
    g: np.ndarray,
    bins: int = HISTOGRAM_BINS,
    value_range: tuple[float, float] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Normalised histograms ``(bins,)`` of two patches on one range (module docstring)."""
    lo, hi = histogram_range(f, g) if value_range is None else value_range
    out = []
    for patch in (f, g):
        v = np.asarray(patch, dtype=np.float64).ravel()
        v = np.clip(v[np.isfinite(v)], lo, hi)
        counts, _ = np.histogram(v, bins=bins, range=(lo, hi))
        total = counts.sum()
        out.append(counts / total if total else counts.astype(np.float64))
    return out[0], out[1]


def chi_square(h1: np.ndarray, h2: np.ndarray) -> float:
    """The paper's chi-square distance ``2 sum (H1-H2)^2 / (H1+H2)`` (empty bins skipped)."""
    h1, h2 = np.asarray(h1, dtype=np.float64), np.asarray(h2, dtype=np.float64)
    s = h1 + h2
    nz = s > 0
    return float(2.0 * np.sum((h1[nz] - h2[nz]) ** 2 / s[nz]))


def kl_divergence(h1: np.ndarray, h2: np.ndarray, eps: float = KL_EPSILON) -> float:
    """The paper's Kullback-Leibler divergence ``sum H1 log(H1/H2)``, with ``eps`` added."""
    h1, h2 = np.asarray(h1, dtype=np.float64), np.asarray(h2, dtype=np.float64)
    nz = h1 > 0
    return float(np.sum(h1[nz] * np.log((h1[nz] + eps) / (h2[nz] + eps))))


def opencv_histogram(image8: np.ndarray, bins: int = 256) -> np.ndarray:
    """Counts ``(bins,)`` of a uint8 image as ``cv2.calcHist([image8], [0], None, [bins],
    [0, 255])`` gives them (value 255 is beyond the range and left out)."""
    values = np.asarray(image8).ravel().astype(np.int64)
    inside = values[values < 255]
    return np.bincount(inside * bins // 255, minlength=bins).astype(np.float64)


def chi_square_alt(h1: np.ndarray, h2: np.ndarray) -> float:
    """OpenCV's ``HISTCMP_CHISQR_ALT``: ``2 sum (H1-H2)^2 / (H1+H2)`` (empty bins skipped)."""
    return chi_square(h1, h2)


def kl_div_opencv(h1: np.ndarray, h2: np.ndarray) -> float:
    """OpenCV's ``HISTCMP_KL_DIV``: ``sum H1 log(H1 / H2)``, an empty ``H2`` bin as 1e-10."""
    p, q = np.asarray(h1, dtype=np.float64), np.asarray(h2, dtype=np.float64)
    nz = np.abs(p) > np.finfo(np.float64).eps
    q = np.where(np.abs(q) <= np.finfo(np.float64).eps, OPENCV_EMPTY, q)
    return float(np.sum(p[nz] * np.log(p[nz] / q[nz])))
