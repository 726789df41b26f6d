"""lambertian_law: adaptive (core/adaptive.py): flat output, chunk == stream, bounded state."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sss_canonical_ros.core import (
    AngularResponse,
    CanonicalConfig,
    CanonicalTransform,
    beam_k,
    beam_pattern,
    canonicalize,
)
from sss_canonical_ros.core.parameters import config_from_parameters, validate_parameters
from sss_canonical_ros.errors import ConfigError

DR = 0.04
N = 300
WINDOW = 20


def _config(**changes: object) -> CanonicalConfig:
    base = dict(slant_resolution=DR, ground_resolution=0.08, lambertian_law="adaptive",
                adaptive_window=WINDOW)
    base.update(changes)
    return CanonicalConfig(**base)


def _render(altitudes: np.ndarray, response: tuple, rng: np.random.Generator) -> np.ndarray:
    """Display rows of a uniform floor seen through ``response[side](theta)`` and the beam."""
    cfg = _config()
    r = (np.arange(N) + 0.5) * DR
    rows = np.zeros((altitudes.size, 2 * N))
    for i, h in enumerate(altitudes):
        cos_t = np.clip(h / r, 0.0, 1.0)
        sin_t = np.sqrt(1.0 - cos_t * cos_t)
        theta = np.arccos(cos_t)
        beam = beam_pattern(cos_t, sin_t, cfg.depression_deg, beam_k(cfg.beam_width_deg))
        sides = [resp(theta) * beam * rng.gamma(4.0, 0.25, N) for resp in response]
        sides = [np.where(r > h, s, 0.01) for s in sides]
        rows[i] = np.concatenate([sides[0][::-1], sides[1]])
    return rows


def _angle_means(
    canonical: np.ndarray, altitudes: np.ndarray, dg: float, min_count: int = 50
) -> np.ndarray:
    """Mean of the canonical bins in 5 degree incidence bins from 30 to 85 degrees."""
    m = canonical.shape[1] // 2
    g = (np.arange(m) + 0.5) * dg
    offsets = np.concatenate([g[::-1], g])
    angle = np.degrees(np.arctan(offsets[None, :] / altitudes[:, None]))
    means = []
    for lo in range(30, 85, 5):
        sel = (angle >= lo) & (angle < lo + 5) & np.isfinite(canonical)
        if sel.sum() > min_count:
            means.append(canonical[sel].mean())
    return np.array(means)


def _cv(values: np.ndarray) -> float:
    return float(values.std() / values.mean())


responses = st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(0.5, 3.0), st.floats(-3, 3))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(coeffs=responses, seed=st.integers(0, 2**16))
def test_unknown_angular_response_comes_out_flat_once_the_window_is_full(coeffs, seed):
    a, b, gain, c = coeffs

    def port(t):
        return 100.0 * np.exp(a * t + b * t * t)

    def starboard(t):
        return 100.0 * gain * np.exp(c * t)

    rng = np.random.default_rng(seed)
    alts = 4.0 + 0.3 * np.sin(np.arange(3 * WINDOW) / 7.0)
    rows = _render(alts, (port, starboard), rng)
    out = canonicalize(rows, alts, _config())
    full = slice(WINDOW, None)
    means = _angle_means(out[full], alts[full], 0.08)
    assert means.size >= 8
    assert _cv(means) < 0.04, means
    assert abs(np.nanmean(out[full]) - 1.0) < 0.05


def test_a_fixed_law_leaves_the_same_floor_uneven():
    rng = np.random.default_rng(1)
    alts = np.full(3 * WINDOW, 4.0)
    rows = _render(alts, (lambda t: 50 * np.exp(2 * t), lambda t: 50 * np.exp(-2 * t)), rng)
    fixed = _angle_means(canonicalize(rows, alts, _config(lambertian_law="cos2")), alts, 0.08)
    adaptive = _angle_means(canonicalize(rows, alts, _config())[WINDOW:], alts[WINDOW:], 0.08)
    assert _cv(fixed) > 0.3
    assert _cv(adaptive) < 0.04


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cuts=st.lists(st.integers(1, 44), max_size=6), window=st.integers(1, 12))
def test_a_chunk_equals_the_same_pings_streamed_in_smaller_chunks(cuts, window):
    rng = np.random.default_rng(3)
    alts = 3.0 + rng.uniform(0, 2, 45)
    alts[[5, 17]] = np.nan  # pings without altitude pass through without learning
    rows = _render(np.nan_to_num(alts, nan=4.0), (lambda t: 80 + 0 * t, lambda t: 20 + 60 * t),
                   rng).astype(np.uint16)
    cfg = _config(adaptive_window=window)
    whole = canonicalize(rows, alts, cfg)
    one = CanonicalTransform(cfg)
    streamed = np.stack([one(row, h) for row, h in zip(rows, alts, strict=True)])
    chunked_t = CanonicalTransform(cfg)
    edges = [0, *sorted(set(cuts)), 45]
    chunked = np.concatenate([chunked_t(rows[a:b], alts[a:b])
                              for a, b in zip(edges, edges[1:], strict=False) if b > a])
    staged = CanonicalTransform(cfg).stages(rows, alts).canonical
    np.testing.assert_array_equal(whole, streamed)
    np.testing.assert_array_equal(whole, chunked)
    np.testing.assert_array_equal(whole, staged)


def test_state_is_bounded_and_forgets_pings_older_than_the_window():
    est = AngularResponse(window=10)
    theta = np.linspace(20, 80, 200)
    sizes = None
    for level in (1.0, 5.0):
        for _ in range(10):
            est.update(np.full((2, 200), level), theta)
        table = est.table()
        have = np.isfinite(table)
        np.testing.assert_allclose(table[have], level, rtol=1e-12)
        state = [a.nbytes for a in vars(est).values() if isinstance(a, np.ndarray)]
        assert sizes is None or state == sizes
        sizes = state
    assert est.filled == 10 and est.pings_seen == 20
    for _ in range(1000):  # many more pings: same memory, totals still exact
        est.update(np.full((2, 200), 2.0), theta)
    np.testing.assert_allclose(est.table()[have], 2.0, rtol=1e-12)
    assert [a.nbytes for a in vars(est).values() if isinstance(a, np.ndarray)] == sizes


def test_one_bright_ping_moves_the_estimate_by_a_bounded_amount():
    est = AngularResponse(window=50)
    theta = np.linspace(30, 80, 300)
    for _ in range(50):
        est.update(np.ones((2, 300)), theta)
    est.update(np.full((2, 300), 1e6), theta)  # a glitch, or a huge target
    assert np.nanmax(est.table()) <= (49 + 20) / 50 + 1e-9


def test_starts_sensibly_from_the_first_ping():
    rng = np.random.default_rng(5)
    alts = np.array([np.nan, 4.0, 4.1])
    rows = _render(np.array([4.0, 4.0, 4.1]), (lambda t: 300 * np.exp(-3 * t),) * 2, rng)
    out = canonicalize(rows, alts, _config())
    fixed = canonicalize(rows, alts, _config(lambertian_law="none"))
    np.testing.assert_array_equal(np.isnan(out), np.isnan(fixed))  # no new holes
    assert np.isnan(out[0]).all()
    means = _angle_means(out[1:2], alts[1:2], 0.08, min_count=3)
    assert means.size >= 5 and _cv(means) < 0.1  # the first ping is flat against itself


def test_angles_without_data_borrow_the_nearest_bin_and_sides_borrow_each_other():
    est = AngularResponse(window=5)
    assert (est.response(np.array([10.0, 50.0])) == 1.0).all()  # nothing learnt: law none
    values = np.full((2, 3), np.nan)
    values[0] = [2.0, 4.0, 6.0]  # port only, at 40, 50 and 60 degrees
    est.update(values, np.array([40.5, 50.5, 60.5]))
    got = est.response(np.array([10.0, 45.5, 89.0]))
    np.testing.assert_allclose(got[0], [2.0, 3.0, 6.0])
    np.testing.assert_allclose(got[1], got[0])  # starboard has no data yet: port's profile


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "10"])
def test_adaptive_window_is_validated(bad):
    with pytest.raises(ConfigError, match="adaptive_window must be"):
        _config(adaptive_window=bad)


def test_adaptive_window_is_a_node_parameter():
    values = validate_parameters({"lambertian_law": "adaptive", "adaptive_window": 7})
    assert config_from_parameters(values).adaptive_window == 7
    with pytest.raises(ConfigError, match="adaptive_window must be in"):
        validate_parameters({"adaptive_window": 0})


def test_the_window_does_not_change_fixed_laws():
    rows = np.random.default_rng(0).uniform(1, 100, (4, 2 * N))
    a = canonicalize(rows, 5.0, _config(lambertian_law="cos", adaptive_window=1))
    b = canonicalize(rows, 5.0, _config(lambertian_law="cos", adaptive_window=500))
    np.testing.assert_array_equal(a, b)
    assert math.isclose(np.nanmean(a), np.nanmean(b))
