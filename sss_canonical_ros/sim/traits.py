"""Give a real or simulated survey the traits of other sonars, with the truth kept.

Real first returns come in two kinds (docs/real-sonars.md): a narrow sidescan beam tilted down
sees nothing at nadir, so the seafloor echo ramps up from where the beam's lower edge meets the
floor (the repository's Marine Sonic file: from 1.15 h); a wide beam sees nadir, where the
floor returns a sharp specular spike at exactly 1.00 h (a Reson SeaBat: 6 times the far-range
level). These functions turn display rows ``(N, 2n)`` (float, linear echo level) recorded at
known altitudes into rows with such traits, so a test or a benchmark knows the altitude the
sonar should find:

- :func:`nadir_echo`: the floor seen from nadir out: the gap between ``h`` and the beam edge
  filled with the floor's level, and a specular spike at ``h``;
- :func:`water_column_target`: a long bright target in the water column on one side (a fish
  school, a tow cable's wake, a thermocline), the thing a first-return tracker must not take;
- :func:`wreck_echo`: a wreck (or any object standing on the floor) under the track, whose
  top returns before the floor on both sides;
- :func:`aerated_water`: a water column as loud as the floor (aeration, a wake, a noise
  burst), where no first return stands out: the pick fails;
- :func:`downsample`, :func:`quantise`: fewer samples, 1- or 2-byte samples;
- :func:`seabat_survey`: all of these on one simulated wide-beam line (the sonar-altitude
  bridging's test and benchmark survey).

>>> import numpy as np

from sss_canonical_ros.sim.options import SurveyOptions
from sss_canonical_ros.sim.survey import simulate_survey
>>> rows = np.full((2, 200), 10.0)
>>> rows[:, :60] = rows[:, 140:] = 1000.0      # the floor from sample 40 out on both sides
>>> out = nadir_echo(rows, np.array([2.0, 2.0]), slant_resolution=0.05, seed=0)
>>> bool(out[0, 100 + 40] > 3000)   # starboard sample 40 (r = 2.0 m) holds the spike
True
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sss_canonical_ros.sim.options import SurveyOptions
from sss_canonical_ros.sim.survey import simulate_survey

__all__ = [
    "SeabatSurvey",
    "aerated_water",
    "downsample",
    "nadir_echo",
    "quantise",
    "seabat_survey",
    "water_column_target",
    "wreck_echo",
]


def _ranges(n: int, dr: float) -> np.ndarray:
    return (np.arange(n) + 0.5) * dr


def _sides(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = rows.shape[1] // 2
    return rows[:, :n][:, ::-1], rows[:, n:]  # views, near to far


def nadir_echo(rows: np.ndarray, altitudes: np.ndarray, slant_resolution: float, *,
               spike_ratio: float = 6.0, spike_width: float = 0.03, edge: float = 1.2,
               seed: int = 0) -> np.ndarray:
    """Float copy of ``rows`` as a wide beam would see the floor: from ``h`` to
    ``edge * h`` the floor's level (the median over 1.3 h to 2 h) with speckle, and over
    ``h`` to ``(1 + spike_width) h`` a specular spike of ``spike_ratio`` times that level."""
    rng = np.random.default_rng(seed)
    out = np.array(rows, dtype=np.float64)
    n = out.shape[1] // 2
    r = _ranges(n, slant_resolution)
    for side in _sides(out):
        for x, h in zip(side, altitudes, strict=True):
            if not np.isfinite(h):
                continue
            far = (r >= 1.3 * h) & (r <= 2.0 * h)
            level = float(np.median(x[far])) if far.any() else float(np.median(x))
            gap = (r >= h) & (r < edge * h)
            x[gap] = level * rng.gamma(4.0, 0.25, size=int(gap.sum()))
            spike = (r >= h) & (r <= (1.0 + spike_width) * h)
            x[spike] = spike_ratio * level * rng.gamma(8.0, 1.0 / 8.0, size=int(spike.sum()))
    return out


def water_column_target(rows: np.ndarray, altitudes: np.ndarray, slant_resolution: float,
                        pings: slice, *, side: int = 0, start: float = 0.45,
                        stop: float = 0.75, level_ratio: float = 1.0,
                        seed: int = 1) -> np.ndarray:
    """Float copy of ``rows`` with a bright target from ``start * h`` to ``stop * h`` in the
    water column of ``side`` (0 port, 1 starboard) over ``pings``, at ``level_ratio`` times
    the floor's median level."""
    return _echo_band(rows, altitudes, slant_resolution, pings, (side,),
                      lambda h, r: (r >= start * h) & (r <= stop * h), level_ratio, seed)


def _echo_band(rows: np.ndarray, altitudes: np.ndarray, slant_resolution: float,
               pings: slice, sides: tuple[int, ...],
               band: Callable[[float, np.ndarray], np.ndarray], level_ratio: float,
               seed: int) -> np.ndarray:
    """Float copy of ``rows`` where, over ``pings`` on ``sides`` (0 port, 1 starboard), the
    samples ``band(h, r)`` selects echo 4-look speckle at ``level_ratio`` times the floor's
    median level over [1.3 h, 2 h]."""
    rng = np.random.default_rng(seed)
    out = np.array(rows, dtype=np.float64)
    r = _ranges(out.shape[1] // 2, slant_resolution)
    views = _sides(out)
    for side in sides:
        for i in range(*pings.indices(out.shape[0])):
            h, x = altitudes[i], views[side][i]
            level = float(np.median(x[(r >= 1.3 * h) & (r <= 2.0 * h)]))
            mask = band(h, r)
            x[mask] = level_ratio * level * rng.gamma(4.0, 0.25, size=int(mask.sum()))
    return out


def wreck_echo(rows: np.ndarray, altitudes: np.ndarray, slant_resolution: float,
               pings: slice, *, height: float = 2.0, length: float = 0.15,
               level_ratio: float = 4.0, seed: int = 2) -> np.ndarray:
    """Float copy of ``rows`` with an object ``height`` m tall under the track over ``pings``:
    on both sides a return from ``h - height`` over ``length * h`` of slant range (its top
    and flanks), ``level_ratio`` times the floor's median level, ahead of the floor's own."""
    def band(h: float, r: np.ndarray) -> np.ndarray:
        top = max(h - height, 0.2 * h)
        return (r >= top) & (r <= top + length * h)

    return _echo_band(rows, altitudes, slant_resolution, pings, (0, 1), band, level_ratio, seed)


def aerated_water(rows: np.ndarray, altitudes: np.ndarray, slant_resolution: float,
                  pings: slice, *, level_ratio: float = 1.0, seed: int = 3) -> np.ndarray:
    """Float copy of ``rows`` whose water column (from the first sample to ``h``) over
    ``pings`` echoes at ``level_ratio`` times the floor's median level on both sides."""
    return _echo_band(rows, altitudes, slant_resolution, pings, (0, 1),
                      lambda h, r: r < h, level_ratio, seed)


@dataclass(frozen=True)
class SeabatSurvey:
    """One simulated wide-beam line with the traits of :func:`seabat_survey`: ``rows``
    ``(N, 2n)`` uint8, the true ``altitudes`` ``(N,)`` m, ``stamps`` ``(N,)`` s, the slant
    range per side (m), and which pings carry which trait (``gaps``: the runs of aerated
    water, where the pick must fail)."""

    rows: np.ndarray
    altitudes: np.ndarray
    stamps: np.ndarray
    slant_range: float
    slant_resolution: float
    wreck: slice
    targets: tuple[slice, ...]
    gaps: tuple[slice, ...]


def seabat_survey(pings: int = 1033, samples: int = 1024, seed: int = 11) -> SeabatSurvey:
    """A SeaBat-type line: a 90 deg beam tilted 30 deg that sees nadir (a sharp specular echo
    at ``h``), over a floor whose altitude varies by 1.5 m; a wreck 2.5 m tall under the track
    (25 pings); water-column targets crossing the first return (a school over both sides from
    0.85 h to 1.05 h, a fish on one side); and runs of 1 to 15 pings of aerated water where no
    first return stands out (every 40 pings or so: 24 runs, 182 pings)."""
    o = SurveyOptions(lines=1, pings=pings, samples=samples, slant_range=40.0, blocks=20,
                      altitudes=(8.0,), altitude_amplitude=1.5, beam_width_deg=90.0,
                      depression_deg=30.0, seed=seed)
    line = simulate_survey(o).lines[0]
    h, dr = line.altitudes, o.slant_resolution
    rows = nadir_echo(line.raw.astype(np.float64), h, dr, seed=seed)
    wreck = slice(pings // 3, pings // 3 + 25)
    rows = wreck_echo(rows, h, dr, wreck, height=2.5, seed=seed + 1)
    school = slice(int(0.55 * pings), int(0.55 * pings) + 30)
    rows = water_column_target(rows, h, dr, school, side=0, start=0.85, stop=1.05, seed=seed + 2)
    rows = water_column_target(rows, h, dr, school, side=1, start=0.85, stop=1.05, seed=seed + 3)
    fish = slice(int(0.75 * pings), int(0.75 * pings) + 12)
    rows = water_column_target(rows, h, dr, fish, side=1, start=0.6, stop=0.95,
                               level_ratio=2.0, seed=seed + 4)
    rng = np.random.default_rng(seed + 5)
    gaps, at = [], 20
    while at < pings - 20:
        run = int(rng.integers(1, 16))
        gaps.append(slice(at, at + run))
        rows = aerated_water(rows, h, dr, gaps[-1], seed=seed + 6 + len(gaps))
        at += run + int(rng.integers(25, 45))
    return SeabatSurvey(quantise(rows, "u1"), h, line.stamps, o.slant_range, dr, wreck,
                        (school, fish), tuple(gaps))


def downsample(rows: np.ndarray, factor: int) -> np.ndarray:
    """Mean of ``factor`` neighbouring samples per side: ``(N, 2n)`` -> ``(N, 2n/factor)``."""
    rows = np.asarray(rows, dtype=np.float64)
    n = rows.shape[1] // 2
    m = n // factor
    port, starboard = _sides(rows)
    near = [s[:, : m * factor].reshape(len(rows), m, factor).mean(axis=2)
            for s in (port, starboard)]
    return np.concatenate([near[0][:, ::-1], near[1]], axis=1)


def quantise(rows: np.ndarray, dtype: str, full_scale_quantile: float = 99.9) -> np.ndarray:
    """Rows scaled so the ``full_scale_quantile`` % sample is full scale, as ``dtype``
    integers (``u1`` or ``<u2``; saturating, as a recorder does)."""
    rows = np.asarray(rows, dtype=np.float64)
    full = float(np.iinfo(np.dtype(dtype)).max)
    top = float(np.percentile(rows, full_scale_quantile)) or 1.0
    return np.clip(np.rint(rows * (full / top)), 0, full).astype(dtype)
