"""``sensor_msgs/msg/Image`` <-> ping arrays (docs/spec.md sections 2, 3), for any message object.

Works on anything with the Image fields (``height``, ``width``, ``encoding``, ``is_bigendian``,
``step``, ``data``): an rclpy message, a rosbags-deserialised one, or a dict-like stand-in. Every
check that fails raises :class:`~sss_canonical_ros.errors.PingFormatError` saying what was wrong.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from sss_canonical_ros.errors import PingFormatError

__all__ = [
    "CANONICAL_ENCODING",
    "PING_ENCODINGS",
    "canonical_image_fields",
    "image_to_ping",
    "mono8_image_fields",
    "ping_encoding",
    "ping_from_buffer",
    "ping_image_fields",
]

#: Image encodings accepted for a raw ping, and the sample type of each.
PING_ENCODINGS: dict[str, np.dtype] = {
    "mono8": np.dtype(np.uint8),
    "8UC1": np.dtype(np.uint8),
    "mono16": np.dtype(np.uint16),
    "16UC1": np.dtype(np.uint16),
    "32FC1": np.dtype(np.float32),
    "64FC1": np.dtype(np.float64),
}
CANONICAL_ENCODING = "32FC1"


def _as_bytes(data: Any) -> memoryview:
    if isinstance(data, np.ndarray):
        return np.ascontiguousarray(data).view(np.uint8).reshape(-1).data
    try:
        return memoryview(data).cast("B")
    except TypeError:
        return memoryview(bytes(data))  # a list of ints, as some message classes give


def ping_from_buffer(
    data: Any,
    encoding: str,
    height: int,
    width: int,
    step: int,
    is_bigendian: bool,
    layout: str = "row",
) -> np.ndarray:
    """A display row ``(2n,)`` in the sample type of ``encoding`` (a copy, native byte order).

    ``layout`` ``row``: height 1, width 2n, display order. ``rows``: height 2, row 0 port near
    to far, row 1 starboard near to far.
    """
    dtype = PING_ENCODINGS.get(encoding)
    if dtype is None:
        raise PingFormatError(
            f"encoding {encoding!r} is not a ping encoding; use one of {', '.join(PING_ENCODINGS)}"
        )
    want_height = {"row": 1, "rows": 2}.get(layout)
    if want_height is None:
        raise PingFormatError(f"input_layout must be row or rows, got {layout!r}")
    if height != want_height:
        raise PingFormatError(f"input_layout {layout} needs height {want_height}, got {height}")
    if width <= 0:
        raise PingFormatError(f"width must be > 0, got {width}")
    if layout == "row" and width % 2:
        raise PingFormatError(
            f"a display row holds port then starboard: width must be even, got {width}"
        )
    row_bytes = width * dtype.itemsize
    if step < row_bytes:
        raise PingFormatError(f"step {step} is shorter than width * {dtype.itemsize} = {row_bytes}")
    buf = _as_bytes(data)
    if len(buf) != step * height:
        raise PingFormatError(f"data holds {len(buf)} bytes, step * height is {step * height}")
    order: Literal["<", ">"] = ">" if is_bigendian else "<"
    typed = dtype.newbyteorder(order) if dtype.itemsize > 1 else dtype
    raw = np.frombuffer(buf, dtype=np.uint8).reshape(height, step)[:, :row_bytes]
    rows: np.ndarray = np.ascontiguousarray(raw).view(typed).astype(dtype, copy=False)
    if layout == "row":
        row: np.ndarray = rows[0].copy()
        return row
    return np.concatenate([rows[0, ::-1], rows[1]])


def image_to_ping(msg: Any, layout: str = "row") -> np.ndarray:
    """:func:`ping_from_buffer` on the fields of an Image message."""
    try:
        fields = (msg.data, msg.encoding, int(msg.height), int(msg.width), int(msg.step),
                  bool(msg.is_bigendian))
    except AttributeError as e:
        raise PingFormatError(f"not an Image message: {e}") from e
    return ping_from_buffer(*fields, layout=layout)


#: The encoding a raw ping of each sample type is written with.
_ENCODING_OF = {np.dtype(np.uint8): "mono8", np.dtype(np.uint16): "mono16",
                np.dtype(np.float32): "32FC1", np.dtype(np.float64): "64FC1"}


def ping_encoding(dtype: np.dtype) -> str:
    """The Image encoding of a raw ping's sample type (PingFormatError if there is none)."""
    encoding = _ENCODING_OF.get(np.dtype(dtype).newbyteorder("="))
    if encoding is None:
        raise PingFormatError(
            f"samples of type {np.dtype(dtype)} have no Image encoding "
            f"(supported: {', '.join(str(d) for d in _ENCODING_OF)})"
        )
    return encoding


def ping_image_fields(row: np.ndarray, encoding: str | None = None) -> dict[str, object]:
    """The Image fields (less the header) of a raw display row: height 1, little-endian.

    ``encoding`` defaults to the row's own (:func:`ping_encoding`); the row is converted to
    the encoding's sample type.
    """
    encoding = encoding or ping_encoding(np.asarray(row).dtype)
    dtype = PING_ENCODINGS[encoding].newbyteorder("<")
    data = np.ascontiguousarray(row, dtype=dtype).reshape(-1)
    return {
        "height": 1,
        "width": int(data.shape[0]),
        "encoding": encoding,
        "is_bigendian": 0,
        "step": int(data.nbytes),
        "data": data.tobytes(),
    }


def canonical_image_fields(row: np.ndarray) -> dict[str, object]:
    """The Image fields (less the header) of a canonical row: 32FC1, height 1, little-endian."""
    row = np.ascontiguousarray(row, dtype="<f4").reshape(-1)
    return {
        "height": 1,
        "width": int(row.shape[0]),
        "encoding": CANONICAL_ENCODING,
        "is_bigendian": 0,
        "step": int(row.shape[0]) * 4,
        "data": row.tobytes(),
    }


def mono8_image_fields(image: np.ndarray) -> dict[str, object]:
    """The Image fields (less the header) of a ``(rows, cols)`` uint8 picture (a waterfall)."""
    image = np.ascontiguousarray(image, dtype=np.uint8)
    if image.ndim != 2:
        raise ValueError(f"a mono8 picture is 2-D (rows, cols), got shape {image.shape}")
    return {
        "height": int(image.shape[0]),
        "width": int(image.shape[1]),
        "encoding": "mono8",
        "is_bigendian": 0,
        "step": int(image.shape[1]),
        "data": image.tobytes(),
    }
