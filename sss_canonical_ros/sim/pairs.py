"""Patch pairs of a simulated survey, raw and canonical, from its ground-truth keypoint sets."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from sss_canonical_ros.core.config import FIXED_LAWS
from sss_canonical_ros.core.geometry import make_ground_grid
from sss_canonical_ros.core.transform import CanonicalTransform
from sss_canonical_ros.errors import EvaluationError
from sss_canonical_ros.evaluation.pairs import PatchPair, extract_pair, pair_windows
from sss_canonical_ros.sim.survey import SimulatedSurvey, canonical_config
from sss_canonical_ros.sim.truth import KeypointSet, canonical_columns, raw_columns, side_of

__all__ = ["PAIR_METHODS", "canonical_images", "survey_keypoints", "survey_pairs"]

#: The pair folders a survey gets: raw, then one per Lambertian law.
PAIR_METHODS: tuple[str, ...] = ("raw", *FIXED_LAWS)


def canonical_images(survey: SimulatedSurvey, law: str) -> list[np.ndarray]:
    """``(N, 2m)`` canonical image of every line with ``law`` (the core's transform)."""
    config = canonical_config(survey.options, law)
    return [CanonicalTransform(config)(line.raw, line.altitudes) for line in survey.lines]


def survey_keypoints(
    survey: SimulatedSurvey, kset: KeypointSet, line: int, canonical: bool
) -> tuple[np.ndarray, tuple[int, int]]:
    """``(K, 2)`` (row, column) of ``kset`` in a line's raw or canonical image, and its side."""
    opts = survey.options
    ln = survey.lines[line]
    if canonical:
        m = make_ground_grid(opts.ground_resolution, opts.slant_range).n_bins  # as the transform
        cols = canonical_columns(kset.y, ln.offset, m, opts.ground_resolution)
        width = m
    else:
        cols = raw_columns(
            kset.y, ln.offset, ln.altitudes[kset.pings], opts.samples, opts.slant_resolution
        )
        width = opts.samples
    side = side_of(kset.y, ln.offset)
    sides = (width, 2 * width) if side else (0, width)
    return np.column_stack([kset.pings.astype(np.float64), cols]), sides


def _raw_outside_nadir(survey: SimulatedSurvey, line: int, origin: tuple[int, int],
                       shape: tuple[int, int], sides: tuple[int, int]) -> bool:
    """Whether every raw sample of a window sees the seafloor beyond the nadir angle."""
    opts = survey.options
    n = opts.samples
    r0, c0 = origin
    rows, cols = shape
    near = c0 - n if sides[0] >= n else n - (c0 + cols)  # the window's nearest sample index
    r = (near + 0.5) * opts.slant_resolution
    h = float(np.max(survey.lines[line].altitudes[r0 : r0 + rows]))
    return r * math.cos(math.radians(opts.nadir_angle_deg)) > h


def survey_pairs(
    survey: SimulatedSurvey, progress: Callable[[int], None] | None = None
) -> dict[str, dict[str, PatchPair]]:
    """``{method: {set name: pair}}`` for raw and every fixed law.

    A keypoint set is kept only when its windows are whole in every method (raw outside the
    nadir zone, canonical free of NaN), so every method folder holds the same pair names.
    ``progress(pings)`` is called as the survey's pings are transformed (all of them in total).
    """
    pings = sum(line.raw.shape[0] for line in survey.lines)
    step = pings // len(PAIR_METHODS)
    images = {"raw": [line.raw.astype(np.float32) for line in survey.lines]}
    for law in FIXED_LAWS:
        images[law] = canonical_images(survey, law)
        if progress is not None:
            progress(step)
    margin = survey.options.pair_margin
    out: dict[str, dict[str, PatchPair]] = {m: {} for m in PAIR_METHODS}
    for kset in survey.keypoint_sets:
        pairs = _set_pairs(survey, kset, images, margin)
        if pairs is not None:
            for method, pair in pairs.items():
                out[method][kset.name] = pair
    if progress is not None:
        progress(pings - step * len(FIXED_LAWS))
    return out


def _set_pairs(survey: SimulatedSurvey, kset: KeypointSet, images: dict[str, list[np.ndarray]],
               margin: int) -> dict[str, PatchPair] | None:
    """The pairs of one keypoint set in every method, or None if a window is not whole."""
    pairs: dict[str, PatchPair] = {}
    for method in PAIR_METHODS:
        canonical = method != "raw"
        kp1, sides1 = survey_keypoints(survey, kset, kset.line1, canonical)
        kp2, sides2 = survey_keypoints(survey, kset, kset.line2, canonical)
        img1, img2 = images[method][kset.line1], images[method][kset.line2]
        try:
            win = pair_windows(kp1, kp2, img1.shape[0], img2.shape[0], sides1, sides2, margin)
        except EvaluationError:  # the set is too wide for its side
            return None
        if not canonical and not (
            _raw_outside_nadir(survey, kset.line1, win.origin1, win.shape, sides1)
            and _raw_outside_nadir(survey, kset.line2, win.origin2, win.shape, sides2)
        ):
            return None
        pair = extract_pair(img1, img2, kp1, kp2, sides1, sides2, margin)
        if canonical and not (np.isfinite(pair.image1).all() and np.isfinite(pair.image2).all()):
            return None
        pairs[method] = pair
    return pairs
