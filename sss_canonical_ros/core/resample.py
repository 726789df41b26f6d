"""Slant -> ground resampling: the overlap-weighted bin means of SPEC section 1.

A side's corrected intensity is a step function of ground range: value ``v_j`` on footprint
``[a_j, a_j + len_j]``. Bin ``i``'s mean is the integral of that step function over the bin
divided by the covered length: the partial footprints at the bin's two edges plus the whole
footprints between them. The whole footprints are summed per bin in one call over all rows,
O(n + m) per side with no Python loop, and, unlike a difference of running sums, a bin's sum
never carries the round-off of other bins' values (the beam correction can amplify a sample
near a null of the pattern by 1e15). Two ways, the same sums in the same order, so the same
bits: ``np.add.reduceat`` over each bin's range of footprints costs per bin, ``np.bincount``
with a bin label per footprint (every footprint lies wholly inside at most one bin) costs per
footprint; :meth:`EdgeGeometry.locate` picks the cheaper from the counts. The covered length
is the same computation on the weights, done in the same call as one more row.

Where the bin edges fall among the footprints depends only on the ping's altitude, so
:class:`EdgeGeometry` is computed once per ping and shared by both sides.

Shapes: ``N`` pings, ``S`` sides, ``n`` samples, ``m`` bins; per-ping geometry is
``(N, 1, ...)`` and broadcasts over the sides.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["MIN_COVER_FRACTION", "EdgeGeometry", "bin_means", "range_sums", "whole_footprint_bins"]

#: Label footprints (bincount) when the bins outnumber this fraction of the footprints;
#: reduceat's cost per bin is then the larger (measured: 2 x 2458 bins over 3300 samples).
LABEL_BINS_PER_FOOTPRINT = 0.5

#: A bin covered by less than this fraction of its width counts as uncovered. It is far below
#: any physical footprint and only keeps round-off slivers (1e-16 m) from making a value.
MIN_COVER_FRACTION = 1e-9


def whole_footprint_bins(footprint: np.ndarray, n: int) -> np.ndarray:
    """``(N, m + 1)`` edge footprints -> ``(N, n)`` int32: the bin each footprint lies wholly in.

    Footprint ``f`` is wholly inside bin ``i`` when ``j_i < f < j_{i+1}`` (``j`` the footprint
    holding each bin edge, non-decreasing); a footprint that holds an edge, or lies before the
    first or beyond the last edge, gets ``m`` (a bin that is dropped).
    """
    n_pings, edges = footprint.shape
    m = edges - 1
    pings = np.arange(n_pings)[:, np.newaxis]
    # Bin i's whole footprints start at j_i + 1: count the starts at or before each footprint.
    starts = (footprint + 1 + pings * (n + 1)).reshape(-1)
    count = np.bincount(starts, minlength=n_pings * (n + 1)).reshape(n_pings, n + 1)
    label = np.cumsum(count[:, :n], axis=1, dtype=np.int32)
    label -= 1
    np.copyto(label, m, where=(label < 0) | (label >= m))
    label.reshape(-1)[(footprint + pings * n).reshape(-1)] = m  # edge footprints: never whole
    return label


def range_sums(padded: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Per bin, the sum of ``x[j_i + 1 : j_{i+1}]``: the footprints wholly inside the bin.

    Args:
        padded: ``(N, R, n + 1)`` values with a zero in the last column (so ``j + 1 = n`` is
            valid): ``R`` rows per ping sharing that ping's footprints. Used as scratch: the
            footprints holding a bin edge are zeroed in place.
        j: ``(N, m + 1)`` int, footprint index of each bin edge, non-decreasing along a row.

    Returns:
        ``(N, R, m)`` float64, 0 where no footprint lies wholly inside a bin.
    """
    n_pings, rows, width = padded.shape
    m = j.shape[1] - 1
    base = (np.arange(n_pings * rows, dtype=np.intp) * width).reshape(n_pings, rows, 1)
    # A footprint holding a bin edge is never wholly inside a bin, so with those zeroed the
    # sums over [j_i + 1, j_{i+1} + 1) are the wanted ones: one index per bin edge.
    index = j[:, None, :] + base  # (N, R, m + 1)
    flat = padded.reshape(-1)
    flat[index] = 0.0
    index += 1
    sums = np.add.reduceat(flat, index.reshape(-1)).reshape(n_pings, rows, m + 1)[..., :m]
    # reduceat gives one element, not 0, for an empty range: no whole footprint there.
    np.copyto(sums, 0.0, where=(j[:, None, 1:] - j[:, None, :-1]) < 2)
    return sums


@dataclass(frozen=True)
class EdgeGeometry:
    """Where the ``m + 1`` bin edges fall among the ``n`` footprints, for ``N`` pings.

    ``footprint`` ``(N, 1, m + 1)`` is the index of the footprint holding each clipped edge.
    Per bin ``(N, 1, m)``: ``near_length`` is the covered length taken from the footprint at
    the bin's near edge and ``far_length`` from the one at its far edge (0 when both edges lie
    in one footprint, which ``near_length`` then holds whole). ``whole_bin`` ``(N, 1, n)``, when
    the bins are dense enough for labels to pay, is the bin each footprint lies wholly inside
    (``m`` for none); None means :func:`range_sums` is the cheaper way.
    """

    footprint: np.ndarray
    near_length: np.ndarray
    far_length: np.ndarray
    whole_bin: np.ndarray | None

    @classmethod
    def locate(
        cls,
        foot_start: np.ndarray,
        foot_length: np.ndarray,
        edge_ground: np.ndarray,
        footprint: np.ndarray,
    ) -> EdgeGeometry:
        """From ``(N, n)`` footprints and ``(N, m + 1)`` clipped edges and their footprint index.

        An index off by one at a footprint boundary is harmless: the offset is clipped into it.
        """
        flat = footprint + (np.arange(footprint.shape[0]) * foot_start.shape[1])[:, np.newaxis]
        length = foot_length.reshape(-1)[flat]
        offset = edge_ground - foot_start.reshape(-1)[flat]
        np.maximum(offset, 0.0, out=offset)
        np.minimum(offset, length, out=offset)
        same = footprint[:, 1:] == footprint[:, :-1]
        # One footprint: the part between the two offsets. Across: the near footprint's tail
        # and the far footprint's head.
        near = np.where(same, offset[:, 1:] - offset[:, :-1], length[:, :-1] - offset[:, :-1])
        far = np.where(same, 0.0, offset[:, 1:])
        n, m = foot_start.shape[1], footprint.shape[1] - 1
        whole = (
            whole_footprint_bins(footprint, n)[:, None]
            if m > LABEL_BINS_PER_FOOTPRINT * n
            else None
        )
        return cls(footprint[:, None], near[:, None], far[:, None], whole)


def bin_means(
    values: np.ndarray, weight: np.ndarray, edges: EdgeGeometry, bin_width: float
) -> np.ndarray:
    """Overlap-weighted mean of ``values`` in every bin.

    Args:
        values: ``(N, S, n)`` corrected intensity, finite everywhere (0 where it has no weight).
        weight: ``(N, 1, n)`` (shared by the sides) or ``(N, S, n)`` covered length of each
            footprint inside the valid interval, 0 for samples that carry no weight.
        edges: where the bin edges fall (:meth:`EdgeGeometry.locate`).
        bin_width: nominal bin width, m, for the coverage threshold.

    Returns:
        ``(N, S, m)`` float64 means, NaN where a bin has no cover.
    """
    n_pings, n_sides, n = values.shape
    n_weights = weight.shape[1]
    rows = n_sides + n_weights
    j = edges.footprint  # (N, 1, m + 1)
    m1 = j.shape[-1]
    # Rows 0..S-1: value x length; rows S..: length (the covered length is the same integral).
    # For reduceat, a zero column at the end keeps its index n valid.
    pad = 1 if edges.whole_bin is None else 0
    weighted = np.empty((n_pings, rows, n + pad))
    weighted[..., n:] = 0.0
    np.multiply(values, weight, out=weighted[:, :n_sides, :n])
    weighted[:, n_sides:, :n] = weight
    if edges.whole_bin is None:
        whole = range_sums(weighted, j[:, 0])
    else:
        # Each footprint adds into its own bin of its own row (bin m of every row is dropped),
        # in footprint order: a bin's sum is the sequential sum of its footprints.
        label = edges.whole_bin + (np.arange(n_pings * rows) * m1).reshape(n_pings, rows, 1)
        whole = np.bincount(label.reshape(-1), weights=weighted.reshape(-1),
                            minlength=n_pings * rows * m1).reshape(n_pings, rows, m1)[..., :-1]

    # The step function's value at each edge's footprint: the intensity, or 1 where covered.
    step = np.empty((n_pings, rows, m1))
    flat = j + (np.arange(n_pings * n_sides).reshape(n_pings, n_sides, 1) * n)
    step[:, :n_sides] = values.reshape(-1)[flat]
    flat_w = j + (np.arange(n_pings * n_weights).reshape(n_pings, n_weights, 1) * n)
    step[:, n_sides:] = weight.reshape(-1)[flat_w] > 0

    integral = whole + step[..., :-1] * edges.near_length
    integral += step[..., 1:] * edges.far_length
    total, cover = integral[:, :n_sides], integral[:, n_sides:]
    with np.errstate(divide="ignore", invalid="ignore"):
        means = total / cover
    np.copyto(means, np.nan, where=cover <= MIN_COVER_FRACTION * bin_width)
    return means
