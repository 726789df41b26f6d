"""Pictures of the evaluation: the paper's Fig. 5 and patch pairs with matches (matplotlib,
through :mod:`sss_canonical_ros.render.plots`).

- :func:`stage_figure`: raw, beam-corrected, angle-corrected and slant-range-corrected
  (canonical) waterfalls side by side, from ``CanonicalTransform.stages``: the first three
  placed by slant range, the canonical one by ground range (port negative), pings along
  track, each panel scaled by its own 2nd..98th percentiles with its colour bar.
- :func:`pair_figure`: a patch pair per method, the two patches side by side, annotated
  keypoints as yellow dots and SIFT matches (when OpenCV is there) as green (correct) or red
  (wrong) lines.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from sss_canonical_ros.core.config import CanonicalConfig
from sss_canonical_ros.core.transform import CanonicalTransform
from sss_canonical_ros.evaluation.descriptors import match_keypoints, opencv_available
from sss_canonical_ros.evaluation.pairs import PatchPair
from sss_canonical_ros.render import plots

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["STAGE_TITLES", "block_mean", "pair_figure", "stage_figure", "stage_panels"]

STAGE_TITLES = ("raw", "beam corrected", "angle corrected", "slant range corrected")


def block_mean(image: np.ndarray, max_height: int, max_width: int) -> np.ndarray:
    """``(H, W)`` -> at most ``(max_height, max_width)`` by integer block means (NaN ignored)."""
    return plots.shrink(image, max_height, max_width).astype(np.float64)


def stage_panels(
    raw: np.ndarray, altitudes: np.ndarray, config: CanonicalConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The four Fig. 5 images of ``raw`` ``(N, 2n)``: raw, beam, angle ``(N, 2n)``, canonical."""
    stages = CanonicalTransform(config).stages(raw, altitudes)
    return (np.asarray(raw, dtype=np.float32), stages.beam_corrected, stages.angle_corrected,
            stages.canonical)


def stage_figure(
    raw: np.ndarray,
    altitudes: np.ndarray,
    config: CanonicalConfig,
    first_ping: int = 0,
    title: str | None = None,
) -> Figure:
    """Fig. 5 of ``raw`` ``(N, 2n)`` pings with their ``altitudes``, as a figure (module doc)."""
    images = stage_panels(raw, altitudes, config)
    titles = list(STAGE_TITLES)
    titles[2] = f"{titles[2]} ({config.lambertian_law})"
    dr, r0 = config.slant_resolution, config.first_sample_range
    panels = [plots.raw_panel(t, img, dr, r0, label) for t, img, label in zip(
        titles[:3], images[:3], ("raw intensity", "beam corrected", "angle corrected"),
        strict=True)]
    panels.append(plots.canonical_panel(titles[3], images[3], config.ground_resolution))
    return plots.waterfall_figure(panels, title=title, first_ping=first_ping,
                            panel_size=(4.2, 5.2))


def pair_figure(
    pairs: Sequence[tuple[str, PatchPair]], scale: int = 1, matches: bool | None = None
) -> Figure:
    """One row per ``(method, pair)``: both patches, keypoints and SIFT matches (a figure)."""
    draw_matches = opencv_available() if matches is None else matches
    panels = []
    for title, pair in pairs:
        found: list[tuple[int, int, bool]] = []
        text = title
        if draw_matches:
            result = match_keypoints(pair.image1, pair.image2, pair.keypoints1,
                                     pair.keypoints2, "sift")
            found = [(a, b, a == b) for a, b in result.pairs]
            text += f", SIFT {result.correct}/{result.total} correct"
        panels.append(plots.PairPanel(text, pair.image1, pair.image2, pair.keypoints1,
                                      pair.keypoints2, found))
    return plots.pair_figure(panels, tile_in=2.4 + 0.8 * max(1, scale))
