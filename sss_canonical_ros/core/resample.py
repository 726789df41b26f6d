"""Slant -> ground resampling: the overlap-weighted bin means of docs/spec.md section 1.

A side's corrected intensity is a step function of ground range: value ``v_j`` on footprint
``[G_j, G_{j+1}]``. Bin ``i``'s mean is the integral of that step function over the bin divided
by the covered length. The bin edges cut every footprint into pieces, each inside one bin:

- the *tail* of footprint ``j``, from ``max(G_j, start of its last bin)`` to ``G_{j+1}``, lies
  in bin ``floor(G_{j+1} / dg)``; a footprint inside one bin is all tail. The footprints run
  near to far, so the tails of one bin are a run of consecutive footprints, summed with one
  ``np.add.reduceat`` over every side and ping;
- every other piece ends at a bin edge, and a bin edge lies inside at most one footprint, so
  those pieces are one per bin: the *head* of bin ``i`` is its part between ``max(G_j, E_i)``
  and ``E_{i+1}``, ``j`` the footprint holding edge ``i + 1``. A bin inside one long footprint
  (coarse samples near the nadir) is such a piece, of the whole bin.

O(n + m) per side with no Python loop. Each bin's sum holds only its own pieces, added in
footprint order, so no bin carries the round-off of another bin's values (a sample near a null
of the beam pattern is amplified by up to 1e15, which a difference of running sums would
spread over every later bin) and a chunk gives the same bits as its pings one at a time. The
runs and the footprint holding each edge are both counted from the same ``floor(G / dg)``
labels, so the pieces tile the footprints exactly, ties included.

Where the pieces fall depends only on the ping's altitude, so :class:`Pieces` is computed once
per ping and shared by both sides.

Shapes: ``N`` pings, ``S`` sides, ``n`` samples (footprints) per side, ``m`` bins per side.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["MIN_COVER_FRACTION", "Pieces", "bin_means"]

#: A bin covered by less than this fraction of its width counts as uncovered. It is far below
#: any physical footprint and only keeps round-off slivers (1e-16 m) from making a value.
MIN_COVER_FRACTION = 1e-9


@dataclass(frozen=True)
class Pieces:
    """The footprints of ``N`` pings cut at the bin edges (one per ping, shared by the sides).

    ``tail`` ``(N, n)``: length of each footprint's last piece; ``run_start`` ``(N, m + 1)``:
    the first footprint whose tail lies in bin ``i`` (``i = m``: beyond the grid), so bin
    ``i``'s tails are footprints ``run_start[i] .. run_start[i + 1] - 1``; ``no_tails``
    ``(N, m)``: bins without any; ``head`` ``(N, m)``: length of each bin's piece that ends at
    its far edge (0 where no footprint holds that edge); ``holder`` ``(N, m)``: the footprint
    that piece belongs to (clipped into range); ``cover`` ``(N, m)``: each bin's length inside
    the footprints' span ``[G_0, G_n]``.
    """

    tail: np.ndarray
    run_start: np.ndarray
    no_tails: np.ndarray
    head: np.ndarray
    holder: np.ndarray
    cover: np.ndarray

    @classmethod
    def cut(cls, foot_edges: np.ndarray, bin_edges: np.ndarray) -> Pieces:
        """Cut ``(N, n + 1)`` footprint edges (ground range, non-decreasing, inside
        ``[0, bin_edges[-1]]``) at the ``(m + 1,)`` bin edges ``i * dg``.

        Footprints clipped to a valid interval simply have zero length outside it.
        """
        n_pings, n1 = foot_edges.shape
        n, m = n1 - 1, bin_edges.shape[0] - 1
        resolution = float(bin_edges[1])
        # The bin holding each footprint edge (truncation is floor: edges are >= 0), and that
        # bin's near edge. An edge rounded a hair below its bin's near edge gives a tail of
        # -1 ulp: harmless, it only moves a sliver of length between neighbouring bins.
        bin_of_edge = (foot_edges * (1.0 / resolution)).astype(np.intp)
        near, far = foot_edges[:, :-1], foot_edges[:, 1:]
        tail = np.multiply(bin_of_edge[:, 1:], resolution)
        np.maximum(tail, near, out=tail)
        np.subtract(far, tail, out=tail)

        # in_or_before[i] = footprint edges in bins 0..i. Edge i + 1 is held by footprint
        # in_or_before[i] - 1, and the tails of bin i end at edges in_or_before[i-1] .. [i] - 1.
        row = np.arange(n_pings)[:, np.newaxis]
        count = np.bincount((bin_of_edge + row * (m + 1)).reshape(-1), minlength=n_pings * (m + 1))
        in_or_before = np.cumsum(count.reshape(n_pings, m + 1), axis=1)
        run_start = np.empty((n_pings, m + 1), dtype=np.intp)
        run_start[:, 0] = 0
        np.subtract(in_or_before[:, :m], 1, out=run_start[:, 1:])
        np.maximum(run_start, 0, out=run_start)
        no_tails = run_start[:, 1:] == run_start[:, :-1]
        holder = in_or_before[:, :m]
        holder -= 1
        held = (holder >= 0) & (holder < n)
        np.maximum(holder, 0, out=holder)
        np.minimum(holder, n - 1, out=holder)
        head = foot_edges.reshape(-1)[holder + row * n1]
        np.maximum(head, bin_edges[:-1], out=head)
        np.subtract(bin_edges[1:], head, out=head)
        np.maximum(head, 0.0, out=head)
        head *= held

        span = np.maximum(bin_edges, foot_edges[:, :1])
        np.minimum(span, foot_edges[:, -1:], out=span)
        cover = span[:, 1:] - span[:, :-1]
        return cls(tail=tail, run_start=run_start, no_tails=no_tails, head=head, holder=holder,
                   cover=cover)


def _gather(per_sample: np.ndarray, pieces: Pieces) -> np.ndarray:
    """``(N, S, n)`` per-sample values -> ``(N, S, m)`` at the footprint of every head."""
    n_pings, rows, n = per_sample.shape
    base = (np.arange(n_pings * rows) * n).reshape(n_pings, rows, 1)
    gathered: np.ndarray = per_sample.reshape(-1)[pieces.holder[:, np.newaxis] + base]
    return gathered


def _bin_sums(per_sample: np.ndarray, tail: np.ndarray, head: np.ndarray,
              pieces: Pieces) -> np.ndarray:
    """``(N, S, n)`` values, ``(N, 1, n)`` tail and ``(N, 1, m)`` head weights -> ``(N, S, m)``
    sums of value x weight over every bin's pieces."""
    n_pings, rows, n = per_sample.shape
    # One zero after the last footprint keeps the run start n of an empty last run valid.
    weighted = np.empty((n_pings, rows, n + 1))
    weighted[..., n] = 0.0
    np.multiply(per_sample, tail, out=weighted[..., :n])
    start = pieces.run_start[:, np.newaxis] + (
        np.arange(n_pings * rows) * (n + 1)).reshape(n_pings, rows, 1)
    sums = np.add.reduceat(weighted.reshape(-1), start.reshape(-1))
    sums = sums.reshape(n_pings, rows, -1)[..., :-1]
    # reduceat gives one element, not 0, for an empty run.
    np.copyto(sums, 0.0, where=pieces.no_tails[:, np.newaxis])
    sums += _gather(per_sample, pieces) * head
    return sums


def bin_means(
    values: np.ndarray,
    pieces: Pieces,
    bin_width: float,
    counted: np.ndarray | None = None,
) -> np.ndarray:
    """Overlap-weighted mean of ``values`` in every bin.

    Args:
        values: ``(N, S, n)`` intensity per side, near to far.
        pieces: where the footprints fall among the bins (:meth:`Pieces.cut`).
        bin_width: nominal bin width, m, for the coverage threshold.
        counted: None when every sample counts (the cover is then the bins' length inside the
            footprints' span); else ``(N, 1 or S, n)`` bool: only those samples count, and
            ``values`` elsewhere are ignored (they may be NaN).

    Returns:
        ``(N, S, m)`` float64 means, NaN where a bin has no cover.
    """
    tail = pieces.tail[:, np.newaxis]
    head = pieces.head[:, np.newaxis]
    if counted is not None:
        values = np.where(counted, values, 0.0)
        cover = _bin_sums(counted.astype(np.float64), tail, head, pieces)
    else:
        cover = pieces.cover[:, np.newaxis]
    total = _bin_sums(values, tail, head, pieces)
    with np.errstate(divide="ignore", invalid="ignore"):
        means: np.ndarray = total / cover
    np.copyto(means, np.nan, where=cover <= MIN_COVER_FRACTION * bin_width)
    return means
