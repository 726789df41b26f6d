"""Slant -> ground resampling: the overlap-weighted bin means of SPEC section 1.

A side's corrected intensity is a step function of ground range: value ``v_j`` on footprint
``[a_j, a_j + len_j]``. Bin ``i``'s mean is the integral of that step function over the bin
divided by the covered length: the partial footprints at the bin's two edges plus the whole
footprints between them. The whole footprints are summed per bin with one ``np.add.reduceat``
over all rows, so the work is O(n + m) per side with no Python loop, and, unlike a difference
of running sums, a bin's sum never carries the round-off of other bins' values (the beam
correction can amplify a sample near a null of the pattern by 1e15). The covered length is the
same computation on the weights, done in the same call as one more row.

Where the bin edges fall among the footprints depends only on the ping's altitude, so
:class:`EdgeGeometry` is computed once per ping and shared by both sides.

Shapes: ``N`` pings, ``S`` sides, ``n`` samples, ``m`` bins; per-ping geometry is
``(N, 1, ...)`` and broadcasts over the sides.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["MIN_COVER_FRACTION", "EdgeGeometry", "bin_means", "range_sums"]

#: A bin covered by less than this fraction of its width counts as uncovered. It is far below
#: any physical footprint and only keeps round-off slivers (1e-16 m) from making a value.
MIN_COVER_FRACTION = 1e-9


def range_sums(padded: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Per bin, the sum of ``x[j_i + 1 : j_{i+1}]``: the footprints wholly inside the bin.

    Where that range is empty (``j_{i+1} - j_i < 2``) the result is garbage, not 0: the caller
    masks those bins (:attr:`EdgeGeometry.no_whole`).

    Args:
        padded: ``(N, R, n + 1)`` values with a zero in the last column (so ``j + 1 = n`` is
            valid): ``R`` rows per ping sharing that ping's footprints. Used as scratch: the
            footprints holding a bin edge are zeroed in place.
        j: ``(N, m + 1)`` int, footprint index of each bin edge, non-decreasing along a row.

    Returns:
        ``(N, R, m)`` float64.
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
    sums = np.add.reduceat(flat, index.reshape(-1)).reshape(n_pings, rows, m + 1)
    return sums[..., :m]  # the last slot runs on into the next row: dropped


@dataclass(frozen=True)
class EdgeGeometry:
    """Where the ``m + 1`` bin edges fall among the ``n`` footprints, for ``N`` pings.

    ``footprint`` ``(N, 1, m + 1)`` is the index of the footprint holding each clipped edge.
    Per bin ``(N, 1, m)``: ``near_length`` is the covered length taken from the footprint at
    the bin's near edge and ``far_length`` from the one at its far edge (0 when both edges lie
    in one footprint, which ``near_length`` then holds whole); ``no_whole`` is True where no
    footprint lies wholly inside the bin.
    """

    footprint: np.ndarray
    near_length: np.ndarray
    far_length: np.ndarray
    no_whole: np.ndarray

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
        no_whole = (footprint[:, 1:] - footprint[:, :-1]) < 2
        return cls(footprint[:, None], near[:, None], far[:, None], no_whole[:, None])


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
    # Rows 0..S-1: value x length; rows S..: length (the covered length is the same integral).
    padded = np.empty((n_pings, rows, n + 1))
    padded[..., n] = 0.0
    np.multiply(values, weight, out=padded[:, :n_sides, :n])
    padded[:, n_sides:, :n] = weight

    j = edges.footprint  # (N, 1, m + 1)
    whole = range_sums(padded, j[:, 0])

    # The step function's value at each edge's footprint: the intensity, or 1 where covered.
    step = np.empty((n_pings, rows, j.shape[-1]))
    flat = j + (np.arange(n_pings * n_sides).reshape(n_pings, n_sides, 1) * n)
    step[:, :n_sides] = values.reshape(-1)[flat]
    flat_w = j + (np.arange(n_pings * n_weights).reshape(n_pings, n_weights, 1) * n)
    step[:, n_sides:] = weight.reshape(-1)[flat_w] > 0

    np.copyto(whole, 0.0, where=edges.no_whole)
    integral = whole
    integral += step[..., :-1] * edges.near_length
    integral += step[..., 1:] * edges.far_length
    total, cover = integral[:, :n_sides], integral[:, n_sides:]
    with np.errstate(divide="ignore", invalid="ignore"):
        means = total / cover
    np.copyto(means, np.nan, where=cover <= MIN_COVER_FRACTION * bin_width)
    return means
