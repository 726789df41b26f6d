"""io/pings.py: Image fields <-> display rows, and every malformed kind refused with a reason."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from sss_canonical_ros.errors import PingFormatError
from sss_canonical_ros.io.pings import (
    PING_ENCODINGS,
    canonical_image_fields,
    image_to_ping,
    mono8_image_fields,
    ping_from_buffer,
)


def _image(row, encoding, bigendian=False, height=1, pad=0):
    dtype = PING_ENCODINGS[encoding].newbyteorder(">" if bigendian else "<")
    data = np.asarray(row).astype(dtype).reshape(height, -1)
    width = data.shape[1]
    step = width * dtype.itemsize + pad
    raw = np.zeros((height, step), dtype=np.uint8)
    raw[:, : width * dtype.itemsize] = data.view(np.uint8).reshape(height, -1)
    return SimpleNamespace(data=raw.tobytes(), encoding=encoding, height=height, width=width,
                           step=step, is_bigendian=int(bigendian))


@pytest.mark.parametrize("encoding", sorted(PING_ENCODINGS))
@pytest.mark.parametrize("bigendian", [False, True])
def test_every_encoding_and_byte_order_round_trips(encoding, bigendian):
    row = np.arange(16) * 3
    got = image_to_ping(_image(row, encoding, bigendian, pad=4 * bigendian))
    assert got.dtype == PING_ENCODINGS[encoding] and got.dtype.isnative
    np.testing.assert_array_equal(got, row.astype(PING_ENCODINGS[encoding]))


def test_rows_layout_is_port_then_starboard_near_to_far():
    port_near_to_far = np.array([1, 2, 3])
    starboard = np.array([4, 5, 6])
    img = _image(np.stack([port_near_to_far, starboard]), "mono8", height=2)
    np.testing.assert_array_equal(image_to_ping(img, "rows"), [3, 2, 1, 4, 5, 6])


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"encoding": "rgb8"}, "is not a ping encoding"),
        ({"height": 2}, "needs height 1, got 2"),
        ({"width": 0}, "width must be > 0"),
        ({"width": 7, "step": 7}, "width must be even"),
        ({"step": 10}, "step 10 is shorter than width * 2 = 16"),
        ({"data": b"\x00" * 15}, "data holds 15 bytes, step * height is 16"),
    ],
)
def test_malformed_images_are_refused_with_a_reason(change, words):
    img = _image(np.arange(8), "mono16")
    for k, v in change.items():
        setattr(img, k, v)
    with pytest.raises(PingFormatError) as e:
        image_to_ping(img)
    assert words in str(e.value)


def test_not_an_image():
    with pytest.raises(PingFormatError, match="not an Image message"):
        image_to_ping(object())


def test_unknown_layout():
    with pytest.raises(PingFormatError, match="input_layout must be row or rows"):
        ping_from_buffer(b"\x00\x00", "mono8", 1, 2, 2, False, layout="columns")


def test_buffers_of_every_kind_are_read():
    import array

    for data in (b"\x01\x02", bytearray(b"\x01\x02"), array.array("B", [1, 2]),
                 np.array([1, 2], dtype=np.uint8), [1, 2]):
        np.testing.assert_array_equal(ping_from_buffer(data, "mono8", 1, 2, 2, False), [1, 2])


def test_output_fields():
    row = np.array([1.5, np.nan, -2.0], dtype=np.float64)
    f = canonical_image_fields(row)
    assert (f["encoding"], f["height"], f["width"], f["step"], f["is_bigendian"]) == (
        "32FC1", 1, 3, 12, 0)
    np.testing.assert_array_equal(np.frombuffer(f["data"], "<f4"), row.astype(np.float32))
    w = mono8_image_fields(np.zeros((4, 6), np.uint8))
    assert (w["height"], w["width"], w["step"], w["encoding"]) == (4, 6, 6, "mono8")
    with pytest.raises(ValueError, match="2-D"):
        mono8_image_fields(np.zeros(4))


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32, np.float64, ">u2"])
def test_raw_ping_fields_round_trip(dtype):
    from sss_canonical_ros.io.pings import ping_encoding, ping_image_fields

    row = (np.arange(12) * 7).astype(dtype)
    fields = ping_image_fields(row)
    assert fields["encoding"] == ping_encoding(row.dtype) and fields["is_bigendian"] == 0
    got = ping_from_buffer(fields["data"], fields["encoding"], 1, fields["width"],
                           fields["step"], False)
    np.testing.assert_array_equal(got, row)
    with pytest.raises(PingFormatError, match="no Image encoding"):
        ping_encoding(np.dtype(np.int32))
