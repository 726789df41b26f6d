"""Figures of the terrain-aware transform (docs/terrain.md): the rays of one ping traced over
its beam plane's profile, and where each model places the seafloor band by band.

Like render/plots.py: matplotlib on the Agg canvas, imported inside the functions; each returns
the Figure and render.plots.save_figure writes it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Protocol

import numpy as np

from sss_canonical_ros.core.terrain import SHADOW
from sss_canonical_ros.core.terrain_transform import SampleGeometry
from sss_canonical_ros.render.plots import _figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure


class Band(Protocol):
    """A band of ground range and a placement error in it (evaluation.terrain.BandShift)."""

    side: str
    near: float
    far: float
    shift: float

__all__ = ["Band", "placement_figure", "traced_rays_figure"]


def traced_rays_figure(geometry: SampleGeometry, offsets: np.ndarray, elevation: np.ndarray,
                       sonar_z: float, slant_centres: np.ndarray, *, every: int = 40,
                       title: str = "") -> Figure:
    """One ping's rays over the terrain of its beam plane, port left.

    ``offsets`` ``(P,)`` signed across-track positions (m, port negative) and ``elevation``
    ``(P,)`` the terrain there; ``sonar_z`` the sonar's elevation; every ``every``-th sample
    is drawn from the sonar to where it meets the terrain (coloured by its incidence on the
    normal), and, as a tick on the dashed flat floor at the nadir's depth, where the flat model
    puts it. Ground in shadow is drawn black along the profile.
    """
    fig = _figure(10.0, 4.2)
    ax = fig.add_subplot()
    ax.plot(offsets, elevation, color="0.35", lw=1.2, label="terrain (DEM)")
    nadir_z = float(np.interp(0.0, offsets, elevation))
    altitude = sonar_z - nadir_z
    ax.axhline(nadir_z, color="0.6", ls="--", lw=0.8, label="flat model's floor")
    import matplotlib
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    norm = Normalize(0.0, 90.0)
    colour = matplotlib.colormaps["viridis"]
    flat = np.sqrt(np.maximum(slant_centres**2 - altitude**2, 0.0))
    for side, sign in ((0, -1.0), (1, 1.0)):
        g, d, inc = geometry.ground[side], geometry.depth[side], geometry.incidence_deg[side]
        lit = np.flatnonzero(np.isfinite(g))
        for j in lit[::every]:
            ax.plot([0.0, sign * g[j]], [sonar_z, sonar_z - d[j]], lw=0.6,
                    color=colour(norm(inc[j])))
            ax.plot([sign * flat[j]] * 2, [nadir_z - 0.15, nadir_z + 0.15], color="tab:red",
                    lw=0.9)
        shadow = geometry.kind[side] == SHADOW
        if shadow.any():  # the hidden ground between the last lit and the next lit sample
            ground = geometry.ground[side]
            for start, stop in _runs(shadow):
                before, after = ground[:start][np.isfinite(ground[:start])], \
                    ground[stop:][np.isfinite(ground[stop:])]
                if before.size and after.size:
                    span = np.linspace(before[-1], after[0], 20) * sign
                    ax.plot(span, np.interp(span, offsets, elevation), color="k", lw=3)
    ax.plot([0.0], [sonar_z], marker="v", color="k", ms=8, ls="", label="sonar")
    ax.plot([], [], color="tab:red", label="flat model's placement")
    ax.plot([], [], color="k", lw=3, label="acoustic shadow")
    sm = ScalarMappable(norm=norm, cmap=colour)
    fig.colorbar(sm, ax=ax, label="incidence on the DEM's normal (deg)")
    ax.set_xlabel("across-track ground range (m), port < 0 < starboard")
    ax.set_ylabel("elevation (m)")
    ax.set_title(title)
    ax.legend(loc="lower left", fontsize=8, ncols=3)
    return fig


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[start, stop)`` of every run of True."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def placement_figure(series: Mapping[str, Sequence[Band]], *, title: str = "") -> Figure:
    """Per band of ground range (port negative), each model's placement error (m): ``series``
    maps a label to its bands (evaluation.terrain.placement_shifts or flat_misplacement)."""
    fig = _figure(8.0, 3.6)
    ax = fig.add_subplot()
    for (label, bands), marker in zip(series.items(), "osd^", strict=False):
        x = [(-1 if b.side == "port" else 1) * 0.5 * (b.near + b.far) for b in bands]
        order = np.argsort(x)
        ax.plot(np.array(x)[order], np.array([b.shift for b in bands])[order], marker=marker,
                ls="-", lw=0.8, label=label)
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_xlabel("band of across-track ground range (m), port < 0 < starboard")
    ax.set_ylabel("placement error (m)")
    ax.set_title(title)
    ax.legend(fontsize=8)
    return fig
