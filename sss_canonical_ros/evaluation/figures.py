"""Pictures of the evaluation: the paper's Fig. 5 and patch pairs with matches (matplotlib,
through :mod:`sss_canonical_ros.render.plots`).

- :func:`stage_figure`: raw, beam-corrected, angle-corrected and slant-range-corrected
  (canonical) waterfalls side by side, from ``CanonicalTransform.stages``: the first three
  placed by slant range, the canonical one by ground range (port negative), pings along
  track, each panel scaled by its own 2nd..98th percentiles with its colour bar.
- :func:`pair_figure`: a patch pair per method, the two patches side by side, annotated
  keypoints as yellow dots and SIFT matches (when OpenCV is there) as green (correct) or red
  (wrong) lines.

``sss-canonical figures`` draws :func:`survey_stage_figure` (Fig. 5 of a survey, its rows read
by :func:`read_rows` as ``replay`` reads them) and :func:`folder_pair_figure` (a pair by name
from a folder of pairs, or of one folder per method).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sss_canonical_ros.core.config import CanonicalConfig
from sss_canonical_ros.core.parameters import config_from_parameters, validate_parameters
from sss_canonical_ros.core.transform import CanonicalTransform
from sss_canonical_ros.errors import EvaluationError
from sss_canonical_ros.evaluation.descriptors import match_keypoints, opencv_available
from sss_canonical_ros.evaluation.pairs import PatchPair, load_pair, method_folders
from sss_canonical_ros.io.survey import Survey, SurveySource
from sss_canonical_ros.render import plots

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["STAGE_TITLES", "block_mean", "folder_pair_figure", "pair_figure", "read_rows",
           "stage_figure", "stage_panels", "survey_stage_figure"]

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


def read_rows(source: SurveySource | str | Path, first: int = 0, count: int = 2000,
              progress: Callable[[int, int | None], None] | None = None
              ) -> tuple[np.ndarray, np.ndarray, float | None]:
    """``(rows (N, 2n), altitudes (N,), slant_resolution or None)`` of the pings with an
    altitude, through the replayer's reader (same altitude association as the node): at most
    ``count`` from the ``first``-th on, of the first ping's layout."""
    rows: list[np.ndarray] = []
    alts: list[float] = []
    dr: float | None = None
    seen = 0
    with Survey(source, progress=progress) as survey:
        for ping in survey:
            if not ping.ok:
                continue
            seen += 1
            if seen <= first:
                continue
            if rows and ping.row.shape != rows[0].shape:
                continue  # a change of sample count mid-survey: draw the first layout only
            rows.append(ping.row)
            alts.append(ping.altitude)
            if dr is None and ping.slant_resolution_from != "default":
                dr = ping.slant_resolution
            if len(rows) >= count:
                break
    if not rows:
        raise EvaluationError(f"{survey.path}: no ping with an altitude to draw")
    return np.stack(rows), np.asarray(alts, dtype=np.float64), dr


def survey_stage_figure(source: SurveySource | str | Path, law: str | None = None,
                        first_ping: int = 0, max_pings: int = 2000,
                        progress: Callable[[int, int | None], None] | None = None) -> Figure:
    """The paper's Fig. 5 of a survey (:func:`stage_figure` of :func:`read_rows`), with its
    parameters, the pings' own slant resolution where they give it, and ``law`` for the
    angle-corrected panel (None: the parameters')."""
    source = SurveySource.of(source)
    rows, alts, dr = read_rows(source, first_ping, max_pings, progress=progress)
    given = dict(source.params)
    if "slant_resolution" not in given:
        if dr is None:
            raise EvaluationError(
                f"{source.path}: the pings do not say their slant resolution; give "
                f"--params FILE.yaml or -p slant_resolution:=METRES"
            )
        given["slant_resolution"] = dr
    if law:
        given["lambertian_law"] = law
    config = config_from_parameters(validate_parameters(given))
    return stage_figure(rows, alts, config, first_ping=first_ping,
                        title=f"{source.path.name}: the stages of the canonical transform")


def folder_pair_figure(folder: str | Path, pair: str | None = None,
                       methods: Sequence[str] | None = None, scale: int = 1
                       ) -> tuple[Figure, str]:
    """:func:`pair_figure` of the pair named ``pair`` (default: the first) in ``folder`` (one
    folder of pairs, or one per method, as ``simulate`` writes under ``pairs/``), for the
    ``methods`` asked (default: all); returns the figure and the pair's name."""
    folder = Path(folder)
    if not folder.is_dir():
        raise EvaluationError(f"{folder} is not a folder of patch pairs")
    found = [(folder.name, folder)] if any(folder.glob("*.npz")) else method_folders(folder)
    if methods:
        found = [(m, p) for m, p in found if m in methods]
    if not found:
        raise EvaluationError(f"{folder} holds no .npz patch pairs (of the methods asked)")
    name = pair or sorted(found[0][1].glob("*.npz"))[0].stem
    chosen = [(m, p / f"{name}.npz") for m, p in found if (p / f"{name}.npz").is_file()]
    if not chosen:
        raise EvaluationError(f"no pair named {name} in {folder}")
    return pair_figure([(m, load_pair(f)) for m, f in chosen], scale=scale), name
