"""Beam pattern and Lambertian laws of docs/spec.md section 1, written on direction cosines.

Every function takes ``cos_theta = h / r`` and ``sin_theta = G(r) / r`` (incidence from the
vertical) rather than angles: the depression angle is ``phi = 90deg - theta``, so
``sin(phi) = cos_theta`` and ``cos(phi) = sin_theta``, and no arccos is needed per sample.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "HALF_POWER_SINC_ARGUMENT",
    "SINGLE_PRECISION_LIMIT",
    "beam_k",
    "beam_pattern",
    "beam_pattern_at_depression",
    "beam_axis_coefficients",
    "inverse_beam_patterns",
    "inverse_sinc4",
    "side_depressions",
    "inverse_lambertian",
    "lambertian",
]

#: The x at which the one-way power sinc(x)^2 = (sin x / x)^2 falls to 1/2.
HALF_POWER_SINC_ARGUMENT = 1.3915573782515098


def _solve_half_power() -> float:
    # Newton on f(x) = sin(x)/x - 1/sqrt(2); kept to document where the constant comes from.
    x = 1.4
    for _ in range(50):
        f = math.sin(x) / x - math.sqrt(0.5)
        df = (x * math.cos(x) - math.sin(x)) / (x * x)
        x -= f / df
    return x


def beam_k(beam_width_deg: float) -> float:
    """Array constant ``k`` whose one-way power is 1/2 at ``sin(beam_width / 2)``.

    For a 60 degree beam ``k = 2.783``, the paper's 2.78.
    """
    return HALF_POWER_SINC_ARGUMENT / math.sin(math.radians(beam_width_deg) / 2.0)


def _sinc(x: np.ndarray) -> np.ndarray:
    """``sin(x) / x``, 1 at 0 (B = 1 at x = 0, docs/spec.md section 1); ``x`` is scratch."""
    zero = x == 0
    out: np.ndarray = np.sin(x)
    with np.errstate(divide="ignore", invalid="ignore"):
        out /= x
    out[zero] = 1.0
    return out


def beam_pattern(
    cos_theta: np.ndarray, sin_theta: np.ndarray, depression_deg: float, k: float
) -> np.ndarray:
    """Two-way beam pattern ``B(phi) = (sin x / x)^4``, ``x = k sin(phi - phi0)``.

    ``sin(phi - phi0) = sin(phi) cos(phi0) - cos(phi) sin(phi0)`` with ``sin(phi) = cos_theta``
    and ``cos(phi) = sin_theta``. Arrays of any matching shape; returns a new array.
    """
    phi0 = math.radians(depression_deg)
    x = cos_theta * (k * math.cos(phi0))
    x -= sin_theta * (k * math.sin(phi0))
    b = _sinc(x)
    b *= b
    b *= b
    return b


#: Where ``|x / sin x|`` stays within this (1 / B <= 4096, 36 dB of correction) the sine is
#: taken in single precision; beyond it, near a null of B, in double (:func:`inverse_sinc4`).
SINGLE_PRECISION_LIMIT = 8.0


def inverse_sinc4(x: np.ndarray) -> np.ndarray:
    """``(x / sin x)^4`` of float64 ``x`` (any shape): 1 at 0, inf at a null; a new float64 array.

    This is ``1 / B`` (docs/spec.md section 1) and the transform's costliest step per sample: a
    float64 sine costs about 5 ns here, numpy's vectorised float32 sine a tenth of that. The
    sine and the quotient are therefore taken in single precision wherever ``|x / sin x| <= 8``:
    the relative error there is at most ``4 (2 + |x cot x|) 2^-24``, below 3e-6 (the argument's
    rounding to float32, amplified by the slope of ``x / sin x``, dominates). Beyond it, near a
    null of B, where that slope grows without bound, the samples are redone in double precision.

    >>> x = np.array([0.0, 1.0, 2.5, np.pi, 4.0])
    >>> q = inverse_sinc4(x)
    >>> float(q[0]), bool(q[3] > 1e60)  # on the axis; at the first null (double precision)
    (1.0, True)
    >>> exact = (x[[1, 2, 4]] / np.sin(x[[1, 2, 4]])) ** 4
    >>> bool(np.all(np.abs(q[[1, 2, 4]] / exact - 1) < 3e-6))
    True
    """
    x32 = x.astype(np.float32)
    q32 = np.sin(x32)
    with np.errstate(divide="ignore", invalid="ignore"):
        np.divide(x32, q32, out=q32)
    # min and max carry a NaN (0/0 at x = 0, a NaN input): the slow path then sorts it out.
    fast = q32.size == 0 or (q32.max() <= SINGLE_PRECISION_LIMIT
                             and q32.min() >= -SINGLE_PRECISION_LIMIT)
    q32 *= q32
    q32 *= q32
    q: np.ndarray = q32.astype(np.float64)
    if not fast:
        slow = ~(np.abs(np.sqrt(np.sqrt(q32))) <= SINGLE_PRECISION_LIMIT)
        xs = x[slow]
        with np.errstate(divide="ignore", invalid="ignore"):
            qs = xs / np.sin(xs)
            qs[xs == 0] = 1.0  # B = 1 on the beam axis
            qs *= qs
            qs *= qs
        q[slow] = qs
    return q


def side_depressions(depression_deg: float, roll_deg: np.ndarray) -> np.ndarray:
    """``(N, 2)`` beam-axis depression per side, deg: ``phi0 - roll`` port, ``phi0 + roll``
    starboard (docs/spec.md section 6.1; REP 103 roll, positive lowers starboard).

    A non-finite roll is taken as level. In plain floats: a ping has one roll, and numpy's
    calls on one number cost more than the arithmetic.

    >>> side_depressions(30.0, np.array([5.0, np.nan])).tolist()
    [[25.0, 35.0], [30.0, 30.0]]
    """
    rolls = np.asarray(roll_deg, dtype=np.float64).ravel().tolist()
    sides = [(depression_deg - r, depression_deg + r) if math.isfinite(r)
             else (depression_deg, depression_deg) for r in rolls]
    return np.array(sides, dtype=np.float64).reshape(-1, 2)


def beam_axis_coefficients(depressions_deg: np.ndarray, k: float) -> np.ndarray:
    """``(..., 2)`` rows ``k (cos phi0, -sin phi0)`` of beam axes depressed by ``phi0`` (deg):
    dotted with a sample's direction cosines ``(cos_theta, sin_theta)`` they give the beam's
    argument ``x = k sin(phi - phi0)`` (:func:`inverse_beam_patterns`).

    In plain floats, one axis at a time: for the one or two axes of a ping that is several
    times cheaper than numpy's calls, and a chunk gets the very same bits as its pings.

    >>> beam_axis_coefficients(np.array([[90.0, 0.0]]), 2.0).round(12).tolist()
    [[[0.0, -2.0], [2.0, -0.0]]]
    """
    d = np.asarray(depressions_deg, dtype=np.float64)
    rows = [(k * math.cos(p), -k * math.sin(p)) for p in map(math.radians, d.ravel().tolist())]
    return np.array(rows, dtype=np.float64).reshape(d.shape + (2,))


def inverse_beam_patterns(directions: np.ndarray, coefficients: np.ndarray) -> np.ndarray:
    """``1 / B`` about each beam axis: the samples' direction cosines ``(N, 2, n)``
    (``[:, 0]`` cos_theta, ``[:, 1]`` sin_theta) and ``(N or 1, S, 2)`` axis coefficients
    (:func:`beam_axis_coefficients`; S = 1 level, 2 per side) -> ``(N, S, n)``; inf at a null.

    The arguments of every axis come from one matrix product (``x = K @ directions``, a
    product per ping, so a chunk and its pings one by one give the same bits).

    >>> theta = np.radians([10.0, 60.0, 80.0])
    >>> d = np.stack([np.cos(theta), np.sin(theta)])[np.newaxis]
    >>> level = inverse_beam_patterns(d, beam_axis_coefficients(np.array([[30.0]]), 2.78))
    >>> rolled = inverse_beam_patterns(d, beam_axis_coefficients(np.array([[25.0, 35.0]]), 2.78))
    >>> level.shape, rolled.shape
    ((1, 1, 3), (1, 2, 3))
    >>> bool(np.allclose(level[0, 0], 1 / beam_pattern(d[0, 0], d[0, 1], 30.0, 2.78)))
    True
    """
    return inverse_sinc4(np.matmul(coefficients, directions))


def inverse_lambertian(
    cos_theta: np.ndarray, sin_theta: np.ndarray, law: str
) -> np.ndarray | None:
    """``1 / L(theta)``: none -> None (no factor), cos -> sec, cos2 -> sec^2, cot -> tan."""
    if law == "none":
        return None
    with np.errstate(divide="ignore", invalid="ignore"):
        if law == "cos":
            sec: np.ndarray = 1.0 / cos_theta
            return sec
        if law == "cos2":
            sec = 1.0 / cos_theta
            sec *= sec
            return sec
        if law == "cot":
            tan: np.ndarray = sin_theta / cos_theta
            return tan
    raise ValueError(f"lambertian_law must be one of none, cos, cos2, cot, got {law!r}")


def beam_pattern_at_depression(phi_deg: np.ndarray | float, depression_deg: float,
                               k: float) -> np.ndarray | float:
    """``B`` at depression angles ``phi_deg`` (degrees); a convenience for plots and tests."""
    phi = np.radians(np.asarray(phi_deg, dtype=np.float64))
    b = beam_pattern(np.sin(phi).reshape(-1), np.cos(phi).reshape(-1), depression_deg, k)
    return b.reshape(phi.shape) if phi.ndim else float(b[0])


def lambertian(cos_theta: np.ndarray, sin_theta: np.ndarray, law: str) -> np.ndarray | float:
    """Lambertian law ``L(theta)``: none -> 1, cos, cos2 -> cos^2, cot -> cos / sin."""
    if law == "none":
        return 1.0
    if law == "cos":
        return cos_theta
    if law == "cos2":
        cos2: np.ndarray = cos_theta * cos_theta
        return cos2
    if law == "cot":
        with np.errstate(divide="ignore", invalid="ignore"):
            cot: np.ndarray = cos_theta / sin_theta
        return cot
    raise ValueError(f"lambertian_law must be one of none, cos, cos2, cot, got {law!r}")
