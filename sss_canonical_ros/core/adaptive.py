"""The adaptive Lambertian law: the angular response learnt online and divided out.

The fixed laws of docs/spec.md section 1 assume the sonar delivers raw echo levels. Most sonars
already apply a time-varied gain (TVG) and their own angle-varying gains, so on real data a
fixed law over- or under-corrects. Offline, surveyors fix this by *empirical gain
normalisation*: average the intensity of a whole line as a function of incidence angle and
divide that profile out. :class:`AngularResponse` is its live counterpart: it keeps, per side,
the mean beam-corrected intensity as a function of incidence angle over the last ``window``
pings and divides every sample by the mean at its angle, so that every angle has unit mean.

How it estimates, per ping (O(n) samples plus O(bins) of bookkeeping, memory fixed by
``window``):

- each seafloor sample the canonical grid keeps (incidence at least ``nadir_angle_deg``,
  ground range within the grid, finite value) goes to the 1 degree incidence bin of its side;
  the ping's per-bin sums and counts are one ``np.bincount``. Which samples count depends on
  the ping's own altitude only, so the transform may skip the samples no bin can use;
- a ring buffer holds the per-ping sums and counts of the last ``window`` pings and running
  totals of both, so the window mean per bin costs O(bins) per ping (the totals are re-summed
  from the ring every ``window`` pings so round-off never accumulates);
- robust to outliers: each sample counts at most :data:`SAMPLE_CLIP` times the current
  estimate at its angle, so a glint, a saturated target or a glitched ping moves the estimate
  by at most a bounded amount. A feature that lasts a good part of the window (a large wreck)
  does become part of the mean: use a window several times its along-track extent;
- the current ping is added before it is normalised, so the law is usable from the first
  ping (it then flattens that ping against itself) and improves as the window fills;
- the estimate at a sample is interpolated linearly between bin centres; angles with no data
  yet take the nearest bin that has data; a side with no data at all borrows the other side's
  profile, and with no data anywhere the factor is 1 (the law ``none``).

A chunk is processed ping by ping in order, so a chunk gives exactly what the same pings
streamed one at a time give. The state starts empty for every new
:class:`~sss_canonical_ros.core.transform.CanonicalTransform` (and for every ``canonicalize()``
call, which treats its chunk as one stream).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "ADAPTIVE",
    "ANGLE_BIN_DEG",
    "SAMPLE_CLIP",
    "AngularResponse",
    "fixed_part",
]

#: The ``lambertian_law`` value that selects this law.
ADAPTIVE = "adaptive"
#: Width of the incidence-angle bins the response is learnt in, degrees.
ANGLE_BIN_DEG = 1.0
#: A sample adds at most this many times the current estimate at its angle.
SAMPLE_CLIP = 20.0


def fixed_part(law: str) -> str:
    """The fixed law the transform applies before any adaptive step: ``none`` for adaptive."""
    return "none" if law == ADAPTIVE else law


class AngularResponse:
    """Mean intensity versus incidence angle per side over the last ``window`` pings.

    Args:
        window: pings the mean is taken over (>= 1).
        min_incidence_deg: samples at smaller incidence (the nadir zone) are not learnt from.
        bin_width_deg: incidence-angle bin width, degrees, in (0, 90].
        clip: a sample counts at most ``clip`` times the current estimate (> 1).
    """

    def __init__(
        self,
        window: int,
        min_incidence_deg: float = 0.0,
        bin_width_deg: float = ANGLE_BIN_DEG,
        clip: float = SAMPLE_CLIP,
    ) -> None:
        if isinstance(window, bool) or not isinstance(window, int) or window < 1:
            raise ValueError(f"adaptive window must be an integer >= 1 ping, got {window!r}")
        if not (0.0 < bin_width_deg <= 90.0):
            raise ValueError(f"bin_width_deg must be in (0, 90], got {bin_width_deg!r}")
        if not (clip > 1.0):
            raise ValueError(f"clip must be > 1, got {clip!r}")
        self._window = window
        self._min_incidence = float(min_incidence_deg)
        self._bin_width = float(bin_width_deg)
        self._clip = float(clip)
        self._n_bins = math.ceil(90.0 / self._bin_width)
        self._centres = (np.arange(self._n_bins) + 0.5) * self._bin_width
        self._ring_sum = np.zeros((window, 2, self._n_bins))
        self._ring_count = np.zeros((window, 2, self._n_bins))
        self._total_sum = np.zeros((2, self._n_bins))
        self._total_count = np.zeros((2, self._n_bins))
        self._seen = 0

    @property
    def window(self) -> int:
        """Pings the mean is taken over."""
        return self._window

    @property
    def pings_seen(self) -> int:
        """Pings added since the start (or the last :meth:`reset`)."""
        return self._seen

    @property
    def filled(self) -> int:
        """Pings the current estimate rests on: ``min(pings_seen, window)``."""
        return min(self._seen, self._window)

    @property
    def angles(self) -> np.ndarray:
        """``(bins,)`` incidence angle of every bin centre, degrees."""
        angles: np.ndarray = self._centres.copy()
        return angles

    def table(self) -> np.ndarray:
        """``(2, bins)`` window mean per side (port, starboard) and angle bin, NaN without data."""
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = self._total_sum / self._total_count
        return np.where((self._total_count > 0) & (mean > 0), mean, np.nan)

    def reset(self) -> None:
        """Forget every ping."""
        for a in (self._ring_sum, self._ring_count, self._total_sum, self._total_count):
            a.fill(0.0)
        self._seen = 0

    def incidence_deg(self, cos_incidence: np.ndarray) -> np.ndarray:
        """``cos(theta)`` (any shape) -> theta in degrees, NaN where not in ``(0, 1)``."""
        c = np.asarray(cos_incidence, dtype=np.float64)
        with np.errstate(invalid="ignore"):
            inside = (c > 0.0) & (c < 1.0)
            return np.where(inside, np.degrees(np.arccos(np.where(inside, c, 0.5))), np.nan)

    def response(self, theta_deg: np.ndarray) -> np.ndarray:
        """``(n,)`` incidence angles (degrees, NaN allowed), or ``(2, n)`` one row per side
        (the terrain's), -> ``(2, n)`` estimated mean.

        Interpolated between bin centres; see the module docstring for the fall-backs.
        """
        theta = np.asarray(theta_deg, dtype=np.float64)
        table = self.table()
        have = np.isfinite(table)
        if not have.any():
            return np.ones((2, theta.shape[-1]))
        out = np.empty((2, theta.shape[-1]))
        for side in (0, 1):
            source = side if have[side].any() else 1 - side
            ok = have[source]
            out[side] = np.interp(theta[side] if theta.ndim == 2 else theta,
                                  self._centres[ok], table[source, ok])
        return out

    def update(self, values: np.ndarray, theta_deg: np.ndarray) -> None:
        """Add one ping: ``values`` ``(2, n)`` beam-corrected, ``theta_deg`` ``(n,)`` or per
        side ``(2, n)``.

        Samples that are not finite or have no incidence angle (NaN) are ignored.
        """
        values = np.asarray(values, dtype=np.float64)
        theta = np.asarray(theta_deg, dtype=np.float64)
        if self._seen:
            cap = self._clip * self.response(theta)
            values = np.minimum(values, np.where(np.isfinite(cap), cap, np.inf))
        use = np.isfinite(values) & np.isfinite(theta)
        index = np.minimum(
            (np.where(np.isfinite(theta), theta, 0.0) / self._bin_width).astype(np.intp),
            self._n_bins - 1,
        )
        flat = (index + np.array([[0], [self._n_bins]]))[use]
        size = 2 * self._n_bins
        sums = np.bincount(flat, weights=values[use], minlength=size).reshape(2, -1)
        counts = np.bincount(flat, minlength=size).astype(np.float64).reshape(2, -1)
        slot = self._seen % self._window
        self._total_sum += sums - self._ring_sum[slot]
        self._total_count += counts - self._ring_count[slot]
        self._ring_sum[slot] = sums
        self._ring_count[slot] = counts
        self._seen += 1
        if self._seen % self._window == 0:
            # Exact totals again, so subtracting old pings never leaves round-off behind.
            self._total_sum = self._ring_sum.sum(axis=0)
            self._total_count = self._ring_count.sum(axis=0)

    def normalise(
        self,
        sides: np.ndarray,
        altitudes: np.ndarray,
        slant_centres: np.ndarray,
        max_ground_range: float = math.inf,
    ) -> np.ndarray:
        """Add each ping in order and divide it by the updated response; a new array.

        Args:
            sides: ``(N, 2, n)`` beam-corrected intensity, sides near to far.
            altitudes: ``(N,)`` m; a ping without a usable altitude is passed through unused.
            slant_centres: ``(n,)`` slant range of every sample centre, m.
            max_ground_range: samples beyond this ground range (m) are not learnt from.

        Returns:
            ``(N, 2, n)`` float64 with unit mean per incidence angle; samples without an
            incidence angle (water column) are returned unchanged.
        """
        out = np.array(sides, dtype=np.float64)
        centres = np.asarray(slant_centres, dtype=np.float64)
        for i, h in enumerate(np.asarray(altitudes, dtype=np.float64)):
            if not (math.isfinite(h) and h > 0):
                continue
            theta = self.incidence_deg(h / centres)
            learn = (theta >= self._min_incidence) & (centres * centres - h * h
                                                      <= max_ground_range * max_ground_range)
            self.normalise_ping(out[i], theta, learn)
        return out

    def normalise_ping(self, values: np.ndarray, theta_deg: np.ndarray,
                       learn: np.ndarray) -> None:
        """Add one ping and divide it by the updated response, in place: ``values`` ``(2, n)``
        beam-corrected, ``theta_deg`` its incidence ``(n,)`` or per side ``(2, n)`` (NaN: none),
        ``learn`` where the ping's samples are learnt from (the samples the grid keeps)."""
        self.update(values, np.where(learn, theta_deg, np.nan))
        scale = self.response(theta_deg)
        np.divide(values, scale, out=values, where=np.isfinite(scale))
