"""Replay's PNG and NPZ, written as streams (block by block from the row spool): the same
pixels as the whole picture scaled and shrunk at once, the same arrays as ``np.savez``."""

from __future__ import annotations

import io

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sss_canonical_ros.render.mono8 import display_limits, to_mono8, write_png_rows
from sss_canonical_ros.replay.outputs import Columns, RowSpool, waterfall_blocks


def _rows(n: int, w: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    rows = rng.gamma(2.0, 0.3, size=(n, w)).astype(np.float32)
    rows[:, w // 2 - 3 : w // 2 + 3] = np.nan  # the nadir gap
    rows[rng.random((n, w)) < 0.01] = np.nan
    return rows


def _whole_picture(rows: np.ndarray, width: int | None) -> np.ndarray:
    """The reference: the whole array scaled at once, flipped, shrunk at once."""
    from PIL import Image

    step = max(1, -(-rows.shape[0] // 512))
    limits = display_limits(np.asarray(rows[::step], dtype=np.float64))
    picture = to_mono8(rows, limits=limits)[::-1]
    if width is not None and picture.shape[1] > width:
        picture = np.asarray(Image.fromarray(np.ascontiguousarray(picture)).resize(
            (width, picture.shape[0]), Image.Resampling.BOX))
    return picture


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(1, 2600), w=st.integers(8, 300), width=st.none() | st.integers(1, 320),
       block=st.sampled_from([1, 7, 1024]), seed=st.integers(0, 2**16))
def test_streamed_png_equals_the_whole_picture(tmp_path_factory, n, w, width, block, seed):
    from PIL import Image

    rows = _rows(n, w, seed)
    want = _whole_picture(rows, width)
    path = tmp_path_factory.mktemp("png") / "w.png"
    write_png_rows(path, waterfall_blocks(rows, width, block), want.shape[0], want.shape[1])
    with Image.open(path) as im:
        assert im.mode == "L" and im.size == (want.shape[1], want.shape[0])
        got = np.asarray(im)
        assert im.info.get("Software") == "sss_canonical_ros"
    np.testing.assert_array_equal(got, want)


def test_png_rows_refuses_wrong_sizes_and_existing_files(tmp_path):
    path = tmp_path / "p.png"
    with pytest.raises(ValueError, match="rows given"):
        write_png_rows(path, [np.zeros((3, 4), np.uint8)], 4, 4)
    with pytest.raises(ValueError, match="4 wide"):
        write_png_rows(path, [np.zeros((3, 5), np.uint8)], 3, 4)
    assert not path.exists()  # nothing half-written stays
    write_png_rows(path, [np.zeros((3, 4), np.uint8)], 3, 4)
    from sss_canonical_ros.errors import SssCanonicalError

    with pytest.raises(SssCanonicalError, match="exists"):
        write_png_rows(path, [np.zeros((3, 4), np.uint8)], 3, 4)


def test_spool_streams_the_npy_body_and_maps_the_same_rows(tmp_path):
    rows = _rows(700, 33, 1)
    spool = RowSpool(tmp_path, 33, np.dtype(np.float32))
    for lo in range(0, 700, 256):
        spool.append(rows[lo : lo + 256])
    np.testing.assert_array_equal(spool.array(), rows)
    np.testing.assert_array_equal(spool[:], rows)  # read, not mapped
    np.testing.assert_array_equal(spool[250:612], rows[250:612])
    np.testing.assert_array_equal(spool[::7], rows[::7])
    assert spool.shape == (700, 33)
    blocks = np.concatenate(list(waterfall_blocks(spool, 20, block=100)))
    np.testing.assert_array_equal(blocks, _whole_picture(rows, 20))
    buf = io.BytesIO()
    spool.copy_to(buf)
    assert buf.getvalue() == rows.tobytes()
    spool.append(rows[:1])  # still appends at the end after a copy
    assert spool.array().shape == (701, 33)
    spool.close()


def test_columns_join_chunks():
    c = Columns({"a": np.int64, "p": np.float64})
    assert c["a"].dtype == np.int64 and c["a"].shape == (0,)
    c.append(a=[1, 2], p=np.ones((2, 2)))
    c.append(a=[3], p=np.zeros((1, 2)))
    np.testing.assert_array_equal(c["a"], [1, 2, 3])
    assert c["p"].shape == (3, 2)
    c.append(a=[4])
    np.testing.assert_array_equal(c["a"], [1, 2, 3, 4])
