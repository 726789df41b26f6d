"""Figures drawn with matplotlib (its Agg canvas, no display, no pyplot state): line plots,
waterfalls with axes in metres, and patch pairs with their matches.

Every function returns the :class:`matplotlib.figure.Figure` (so a caller or a test can read
its axes, labels and size) and :func:`save_figure` writes it. matplotlib is imported inside the
functions only: importing this module costs nothing, so ``sss-canonical --help`` stays fast.

Waterfalls: columns are placed by their signed across-track distance, port negative (slant
range for raw pings, ground range for canonical rows), rows by ping number along track with
the oldest ping at the bottom; each panel is scaled by its own 2nd..98th percentiles (as the
node's waterfall, :func:`~sss_canonical_ros.render.mono8.display_limits`), NaN (no data: the
nadir zone, beyond the range) drawn black, with a colour bar. Large surveys are block-averaged
to at most :data:`MAX_ROWS` x :data:`MAX_COLUMNS` cells first, in row chunks (the rows may be a
memory-mapped spool of any length).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sss_canonical_ros.errors import SssCanonicalError
from sss_canonical_ros.files import PNG, PNG_SOFTWARE, check_output, write_whole
from sss_canonical_ros.render.mono8 import display_limits

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "MAX_COLUMNS",
    "MAX_ROWS",
    "PairPanel",
    "Series",
    "WaterfallPanel",
    "canonical_panel",
    "line_figure",
    "pair_figure",
    "raw_panel",
    "save_figure",
    "shrink",
    "waterfall_figure",
]

#: A waterfall panel is block-averaged to at most this many rows and columns before drawing.
MAX_ROWS = 1000
MAX_COLUMNS = 1000
DPI = 100


@dataclass(frozen=True)
class Series:
    """One line: ``x`` and ``y`` of equal length (NaN breaks the line), a label, a style."""

    label: str
    x: np.ndarray
    y: np.ndarray
    colour: str | None = None
    width: float = 1.5
    style: str = "-"


@dataclass(frozen=True)
class WaterfallPanel:
    """One waterfall: ``rows`` ``(N, W)`` oldest first, columns spanning ``across_m``.

    ``across_m`` is the signed across-track extent (port negative) of the columns, m; with
    ``gap_m`` > 0 the left half spans ``[across_m[0], -gap_m]`` and the right half
    ``[gap_m, across_m[1]]`` (raw pings whose first sample starts at that slant range).
    """

    title: str
    rows: np.ndarray
    across_m: tuple[float, float]
    across_label: str
    colour_label: str = "intensity"
    gap_m: float = 0.0


def raw_panel(title: str, rows: np.ndarray, slant_resolution: float,
              first_sample_range: float = 0.0, colour_label: str = "raw intensity"
              ) -> WaterfallPanel:
    """Raw pings ``(N, 2n)`` in display order, placed by slant range (port negative)."""
    n = rows.shape[1] // 2
    far = first_sample_range + n * slant_resolution
    return WaterfallPanel(title, rows, (-far, far), "slant range (m), port < 0 < starboard",
                          colour_label, gap_m=first_sample_range)


def canonical_panel(title: str, rows: np.ndarray, ground_resolution: float,
                    colour_label: str = "canonical intensity") -> WaterfallPanel:
    """Canonical rows ``(N, 2m)`` placed by ground range (port negative)."""
    far = rows.shape[1] // 2 * ground_resolution
    return WaterfallPanel(title, rows, (-far, far), "ground range (m), port < 0 < starboard",
                          colour_label)


@dataclass(frozen=True)
class PairPanel:
    """One patch pair to draw: both patches, their keypoints ``(K, 2)`` (row, column) and the
    matches ``(index in 1, index in 2, correct)``."""

    title: str
    image1: np.ndarray
    image2: np.ndarray
    keypoints1: np.ndarray
    keypoints2: np.ndarray
    matches: Sequence[tuple[int, int, bool]] = field(default_factory=tuple)


# -- helpers ----------------------------------------------------------------------------------


def _figure(width_in: float, height_in: float) -> Figure:
    """A figure on matplotlib's Agg canvas (no display, no pyplot, thread-safe)."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:  # an optional dependency (the "plots" extra)
        raise SssCanonicalError(
            "pictures need matplotlib: pip install 'sss_canonical_ros[plots]'") from None

    fig = Figure(figsize=(width_in, height_in), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path: str | Path, overwrite: bool = False) -> Path:
    """Write ``fig`` as a PNG at :data:`DPI`, whole or not at all; refuse to overwrite unless
    asked, and even then replace only a PNG this package wrote (sss_canonical_ros.files)."""
    path = Path(path)
    check_output(path, overwrite, PNG)  # before a folder is made for it
    path.parent.mkdir(parents=True, exist_ok=True)
    # The Software text chunk is how a later --overwrite knows the file as the package's own.
    return write_whole(path, lambda f: fig.savefig(f, dpi=DPI, format="png",
                                                   metadata={"Software": PNG_SOFTWARE}),
                       PNG, overwrite)


def shrink(rows: np.ndarray, max_rows: int = MAX_ROWS, max_cols: int = MAX_COLUMNS,
           chunk: int = 4096) -> np.ndarray:
    """``(N, W)`` -> at most ``(max_rows, max_cols)`` float32 by integer block means (NaN
    ignored), reading ``rows`` in chunks (a memory-mapped spool is never loaded whole).

    >>> shrink(np.arange(16.0).reshape(4, 4), 2, 2).tolist()
    [[2.5, 4.5], [10.5, 12.5]]
    """
    n, w = rows.shape
    fy = max(1, math.ceil(n / max_rows))
    fx = max(1, math.ceil(w / max_cols))
    h, wc = n // fy * fy, w // fx * fx  # a partial last block is dropped
    out = np.empty((h // fy, wc // fx), np.float32)
    step = max(fy, chunk // fy * fy)
    for lo in range(0, h, step):
        hi = min(lo + step, h)
        block = np.asarray(rows[lo:hi, :wc], dtype=np.float64)
        block = block.reshape((hi - lo) // fy, fy, wc // fx, fx)
        finite = np.isfinite(block)
        total = np.where(finite, block, 0.0).sum(axis=(1, 3))
        count = finite.sum(axis=(1, 3))
        with np.errstate(invalid="ignore", divide="ignore"):
            out[lo // fy : hi // fy] = np.where(count > 0, total / count, np.nan)
    return out


def _grey():  # noqa: ANN202 - a matplotlib Colormap
    from matplotlib import colormaps

    return colormaps["gray"].with_extremes(bad="black")


# -- line plots -------------------------------------------------------------------------------


def line_figure(
    series: Sequence[Series],
    title: str,
    xlabel: str,
    ylabel: str,
    size: tuple[float, float] = (9.0, 4.2),
    ylim: tuple[float, float] | None = None,
    reference: float | None = None,
) -> Figure:
    """``series`` on one pair of axes, with a legend; ``reference`` draws a dashed level."""
    fig = _figure(*size)
    ax = fig.add_subplot()
    for s in series:
        ax.plot(np.asarray(s.x, float), np.asarray(s.y, float), s.style, label=s.label,
                color=s.colour, linewidth=s.width)
    if reference is not None:
        ax.axhline(reference, color="0.5", linewidth=0.8, linestyle="--")
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return fig


# -- waterfalls -------------------------------------------------------------------------------


def _draw_panel(fig: Figure, ax: Axes, panel: WaterfallPanel, first_ping: int,
                along_label: str, colour_bar: bool) -> None:
    rows = np.asarray(panel.rows) if not isinstance(panel.rows, np.ndarray) else panel.rows
    n = rows.shape[0]
    lo, hi = display_limits(np.asarray(rows[:: max(1, n // 512)], dtype=np.float64))
    # Ping p covers [p - 0.5, p + 0.5] along track, oldest at the bottom.
    y0, y1 = first_ping - 0.5, first_ping + n - 0.5
    left, right = panel.across_m
    halves: list[tuple[np.ndarray, float, float]]
    if panel.gap_m > 0:
        half = rows.shape[1] // 2
        halves = [(rows[:, :half], left, -panel.gap_m), (rows[:, half:], panel.gap_m, right)]
    else:
        halves = [(rows, left, right)]
    image = None
    for part, x0, x1 in halves:
        cols = MAX_COLUMNS // len(halves)
        image = ax.imshow(shrink(part, MAX_ROWS, cols), cmap=_grey(), vmin=lo, vmax=hi,
                          origin="lower", extent=(x0, x1, y0, y1), aspect="auto",
                          interpolation="nearest")
    ax.set_xlim(left, right)
    ax.set_ylim(y0, y1)
    ax.set_title(panel.title)
    ax.set_xlabel(panel.across_label)
    ax.set_ylabel(along_label)
    if colour_bar and image is not None:
        bar = fig.colorbar(image, ax=ax, orientation="horizontal", fraction=0.05, pad=0.02,
                           aspect=40, location="bottom")
        from matplotlib.ticker import MaxNLocator

        bar.locator = MaxNLocator(nbins=4)  # a few readable ticks under a narrow panel
        bar.update_ticks()
        bar.set_label(f"{panel.colour_label} (2..98 %ile; black: no data)", fontsize="small")


def waterfall_figure(
    panels: Sequence[WaterfallPanel],
    title: str | None = None,
    first_ping: int = 0,
    along_label: str = "ping",
    panel_size: tuple[float, float] = (5.0, 5.5),
) -> Figure:
    """The panels side by side, each with its axes in metres and its colour bar."""
    if not panels:
        raise ValueError("a waterfall figure needs at least one panel")
    fig = _figure(panel_size[0] * len(panels), panel_size[1])
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, panel in zip(axes, panels, strict=True):
        _draw_panel(fig, ax, panel, first_ping, along_label, colour_bar=True)
    if title:
        fig.suptitle(title)
    return fig


# -- patch pairs ------------------------------------------------------------------------------


def pair_figure(pairs: Sequence[PairPanel], tile_in: float = 3.2) -> Figure:
    """One row per pair: both patches (pixel axes), keypoints as yellow dots, matches as lines
    between them, green when correct and red when not."""
    from matplotlib.patches import ConnectionPatch

    if not pairs:
        raise ValueError("a pair figure needs at least one pair")
    # Rows as tall as the patches' aspect needs (plus titles and tick labels), no more.
    aspect = max(max(p.image1.shape[0] / p.image1.shape[1], p.image2.shape[0] / p.image2.shape[1])
                 for p in pairs)
    fig = _figure(2 * tile_in + 0.8, (tile_in * aspect + 0.9) * len(pairs) + 0.2)
    axes = fig.subplots(len(pairs), 2, squeeze=False)
    for (a1, a2), pair in zip(axes, pairs, strict=True):
        for ax, img, kps, name in ((a1, pair.image1, pair.keypoints1, "patch 1"),
                                   (a2, pair.image2, pair.keypoints2, "patch 2")):
            lo, hi = display_limits(np.asarray(img, dtype=np.float64))
            ax.imshow(img, cmap=_grey(), vmin=lo, vmax=hi, interpolation="nearest")
            if len(kps):
                ax.plot(kps[:, 1], kps[:, 0], "o", color="gold", markersize=3)
            ax.set_xlabel("column (px)")
            ax.set_title(f"{pair.title}: {name}", fontsize="medium")
        a1.set_ylabel("row (px)")  # patch 2's left edge is where the match lines arrive
        for i, j, correct in pair.matches:
            p1, p2 = pair.keypoints1[i], pair.keypoints2[j]
            fig.add_artist(ConnectionPatch(
                xyA=(p1[1], p1[0]), coordsA=a1.transData, xyB=(p2[1], p2[0]),
                coordsB=a2.transData, color="limegreen" if correct else "red", linewidth=0.8))
    return fig
