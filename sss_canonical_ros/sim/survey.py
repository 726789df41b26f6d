"""simulate_survey(): a whole multi-line survey in memory, with its ground truth."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sss_canonical_ros.core.config import CanonicalConfig
from sss_canonical_ros.sim.forward import intensity_gain, simulate_line
from sss_canonical_ros.sim.options import SurveyOptions
from sss_canonical_ros.sim.seafloor import Seafloor, make_seafloor
from sss_canonical_ros.sim.truth import KeypointSet, choose_keypoint_sets

__all__ = [
    "SimulatedSurvey",
    "SurveyLine",
    "canonical_config",
    "line_altitudes",
    "line_attitude",
    "simulate_survey",
]

#: Seconds between the last ping of a line and the first of the next (the turn).
LINE_GAP_S = 120.0


@dataclass(frozen=True)
class SurveyLine:
    """One survey line: raw display rows and, per ping, the altitude and the stamp."""

    index: int
    offset: float
    """Across-track position of the track, m (positive to starboard)."""
    raw: np.ndarray
    """``(N, 2n)`` display rows in the encoding's sample type."""
    altitudes: np.ndarray
    """``(N,)`` float64, m above the seafloor."""
    stamps_ns: np.ndarray
    """``(N,)`` int64 ping stamps, ns since the epoch (exact, unlike float seconds)."""
    slant_resolution: float
    """m per sample."""
    rolls_deg: np.ndarray | None = None
    """``(N,)`` roll at each ping, degrees (REP 103); None: level."""
    pitches_deg: np.ndarray | None = None
    """``(N,)`` pitch at each ping, degrees (REP 103); None: level."""

    @property
    def stamps(self) -> np.ndarray:
        """``(N,)`` float64 stamps, s since the epoch."""
        return self.stamps_ns / 1e9


@dataclass(frozen=True)
class SimulatedSurvey:
    """A simulated survey: its options, seafloor, lines and ground-truth keypoint sets (not to
    be confused with :class:`sss_canonical_ros.io.survey.Survey`, a recorded one being read)."""

    options: SurveyOptions
    seafloor: Seafloor
    lines: tuple[SurveyLine, ...]
    keypoint_sets: tuple[KeypointSet, ...]
    gain: float
    """The forward model's intensity gain (fraction of full scale per unit reflectivity)."""


def line_altitudes(options: SurveyOptions, line: int) -> np.ndarray:
    """``(N,)`` altitude of ``line`` along the track, m, per ``altitude_profile``."""
    base = options.line_altitudes[line]
    amp = options.altitude_amplitude
    p = np.arange(options.pings, dtype=np.float64)
    if options.altitude_profile == "constant" or amp == 0:
        return np.full(options.pings, base)
    if options.altitude_profile == "sine":
        phase = 2.0 * math.pi * line / max(options.lines, 1)
        return base + amp * np.sin(2.0 * math.pi * p / options.pings + phase)
    return base - amp + 2.0 * amp * p / (options.pings - 1)  # ramp


def line_attitude(options: SurveyOptions, line: int) -> tuple[np.ndarray, np.ndarray]:
    """``(N,)`` roll and pitch of ``line`` at each ping, degrees: sinusoids of the ping time,
    each line with its own phase."""
    t = options.ping_interval * np.arange(options.pings, dtype=np.float64)
    roll = options.roll_amplitude_deg * np.sin(2.0 * math.pi * t / options.roll_period_s
                                               + 1.3 * line)
    pitch = options.pitch_amplitude_deg * np.sin(2.0 * math.pi * t / options.pitch_period_s
                                                 + 0.7 * line)
    return roll, pitch


def canonical_config(options: SurveyOptions, law: str | None = None) -> CanonicalConfig:
    """The transform configuration matching the simulated sonar (``law`` defaults to its own)."""
    return CanonicalConfig(
        slant_resolution=options.slant_resolution,
        ground_resolution=options.ground_resolution,
        max_ground_range=options.slant_range,
        lambertian_law=str(options.law if law is None else law),
        beam_width_deg=options.beam_width_deg,
        depression_deg=options.depression_deg,
        nadir_angle_deg=options.nadir_angle_deg,
    )


def simulate_survey(
    options: SurveyOptions, progress: Callable[[int], None] | None = None
) -> SimulatedSurvey:
    """Simulate every line of the survey ``options`` describes (deterministic for its seed).

    ``progress(pings)`` is called after each line with that line's ping count.
    """
    seeds = np.random.SeedSequence(options.seed).spawn(2 + options.lines)
    res = options.map_resolution
    # Map columns: a whole swath beyond the outer lines, the tracks on cell edges.
    pad_cells = int(math.ceil(options.slant_range / res)) + 2
    y_min = -pad_cells * res
    y_max = options.line_offsets[-1] + pad_cells * res
    seafloor = make_seafloor(
        options.pings, y_min, y_max, options.ping_spacing, res, options.blocks,
        np.random.default_rng(seeds[0]),
    )
    lines = []
    start_ns = round(options.start_time * 1e9)
    interval_ns = round(options.ping_interval * 1e9)
    span_ns = options.pings * interval_ns + round(LINE_GAP_S * 1e9)
    for i, offset in enumerate(options.line_offsets):
        alt = line_altitudes(options, i)
        roll, pitch = line_attitude(options, i)
        raw = simulate_line(
            seafloor, seafloor.column_of(offset), alt, options, np.random.default_rng(seeds[2 + i]),
            rolls_deg=roll if roll.any() else None,
        )
        stamps = start_ns + i * span_ns + interval_ns * np.arange(options.pings, dtype=np.int64)
        lines.append(SurveyLine(i, offset, raw, alt, stamps, options.slant_resolution,
                                roll, pitch))
        if progress is not None:
            progress(options.pings)
    sets = choose_keypoint_sets(
        options, [line.altitudes for line in lines], np.random.default_rng(seeds[1])
    )
    return SimulatedSurvey(options, seafloor, tuple(lines), tuple(sets),
                           intensity_gain(options))
