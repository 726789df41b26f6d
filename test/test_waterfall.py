"""The rolling waterfall: ring order, restart on resize, display scaling, NaN as 0."""

from __future__ import annotations

import numpy as np
import pytest

from sss_canonical_ros.render.mono8 import to_mono8
from sss_canonical_ros.render.waterfall import SAMPLE_COLUMNS, Waterfall, render


def test_newest_row_first_and_oldest_dropped() -> None:
    w = Waterfall(3, 4)
    for i in range(5):
        w.push(np.full(4, float(i)), tag=f"ping {i}")
    snap = w.window()
    assert snap.version == 5 and snap.tag == "ping 4"
    np.testing.assert_array_equal(snap.rows[:, 0], [4.0, 3.0, 2.0])


def test_rows_not_filled_yet_are_nan_and_drawn_black() -> None:
    w = Waterfall(4, 3)
    w.push(np.array([1.0, 2.0, 3.0]))
    w.push(np.array([4.0, np.nan, 6.0]))
    assert np.isnan(w.window().rows[2:]).all()
    picture = w.picture().rows
    assert picture.dtype == np.uint8 and picture.shape == (4, 3)
    assert picture[0, 1] == 0 and (picture[2:] == 0).all()
    assert picture[0, 2] == 255  # the window's largest value, above its 98th percentile


def test_scaling_follows_the_window_not_one_outlier() -> None:
    rng = np.random.default_rng(0)
    window = rng.uniform(0.0, 1.0, (50, 40))
    window[0, 0] = 1e6  # one bright target
    picture = render(window)
    assert np.median(picture) > 100  # the rest still spans the grey levels
    # Small windows: all values enter the percentiles, so to_mono8's picture to a grey level.
    assert np.abs(picture.astype(int) - to_mono8(window).astype(int)).max() <= 1


def test_large_windows_scale_from_a_subsample() -> None:
    rng = np.random.default_rng(1)
    window = rng.gamma(2.0, 1.0, (300, 3 * SAMPLE_COLUMNS)).astype(np.float32)
    diff = render(window).astype(int) - to_mono8(window).astype(int)
    assert np.abs(diff).max() <= 3


def test_resized_keeps_the_newest_rows() -> None:
    w = Waterfall(4, 2)
    for i in range(6):
        w.push(np.full(2, float(i)))
    smaller = w.resized(2)
    np.testing.assert_array_equal(smaller.window().rows[:, 0], [5.0, 4.0])
    larger = w.resized(6)
    window = larger.window().rows[:, 0]
    np.testing.assert_array_equal(window[:4], [5.0, 4.0, 3.0, 2.0])
    assert np.isnan(window[4:]).all()
    larger.push(np.full(2, 6.0))
    assert larger.window().rows[0, 0] == 6.0 and larger.window().rows[1, 0] == 5.0


def test_wrong_width_is_refused() -> None:
    w = Waterfall(2, 5)
    with pytest.raises(ValueError, match=r"\(5,\)"):
        w.push(np.zeros(4))
    with pytest.raises(ValueError, match="height and width"):
        Waterfall(0, 5)


def test_a_height_that_changes_the_stride_keeps_the_rows_shrunk_as_push_would() -> None:
    # As found: Waterfall(500, 2458), one push, resized(20000) raised "could not
    # broadcast input array from shape (0,2458) into shape (0,820)" and killed the live node.
    rng = np.random.default_rng(3)
    w = Waterfall(500, 2458)
    rows = rng.random((3, 2458)).astype(np.float32)
    rows[:, :700] = np.nan  # a nadir gap: blocks without finite bins stay NaN
    for r in rows:
        w.push(r)
    tall = w.resized(20000)
    assert tall.stride > 1 and tall.columns < 2458 and tall.version == 3
    direct = Waterfall(20000, 2458)
    for r in rows:
        direct.push(r)
    np.testing.assert_array_equal(tall.window().rows[:3], direct.window().rows[:3])
    assert np.isnan(tall.window().rows[3:]).all()
    tall.push(rows[0])  # and it keeps taking rows of the grid's width
    assert tall.version == 4
    # Back to a height that keeps rows whole: rows shrunk before cannot be restored exactly,
    # so it starts empty, at the right width, and takes whole rows again.
    short = tall.resized(500)
    assert short.stride == 1 and short.columns == 2458 and np.isnan(short.window().rows).all()
    short.push(rows[1])
    np.testing.assert_array_equal(short.window().rows[0], rows[1])
