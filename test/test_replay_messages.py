"""io/messages.py: each ping and altitude type decoded, and every malformed case refused."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bagfactory import STORE, altitude_msg, header, image_msg

from sss_canonical_ros.errors import PingFormatError, XtfError
from sss_canonical_ros.io.messages import decode_altitude, decode_ping
from sss_canonical_ros.io.xtf_import import xtf_encoding

T = 1_700_000_000_250_000_000


def _raw_sonar_image(samples: np.ndarray, beams: int = 2, dtype: int = 2, big: bool = False,
                     n: int | None = None):
    types = STORE.types
    return types["marine_acoustic_msgs/msg/RawSonarImage"](
        header=header(T),
        ping_info=types["marine_acoustic_msgs/msg/PingInfo"](
            frequency=0.0, sound_speed=1500.0, tx_beamwidths=np.zeros(0, np.float32),
            rx_beamwidths=np.zeros(0, np.float32)),
        sample_rate=30000.0, samples_per_beam=samples.shape[0] if n is None else n, sample0=0,
        tx_delays=np.zeros(0, np.float32), tx_angles=np.zeros(0, np.float32),
        rx_angles=np.zeros(0, np.float32),
        image=types["marine_acoustic_msgs/msg/SonarImageData"](
            is_bigendian=big, dtype=dtype, beam_count=beams,
            data=np.frombuffer(samples.astype(">u2" if big else "<u2").tobytes(), np.uint8).copy()),
    )


def test_image_rows_layout():
    row = np.arange(8, dtype=np.uint16)
    msg = image_msg(row, T, "mono16", True)
    ping = decode_ping("sensor_msgs/msg/Image", msg)
    assert ping.stamp_ns == T and ping.frame_id == "sss" and ping.slant_resolution is None
    np.testing.assert_array_equal(ping.row, row)
    msg.height, msg.width, msg.step = 2, 4, 8  # rows: port near..far, starboard near..far
    ping = decode_ping("sensor_msgs/msg/Image", msg, layout="rows")
    np.testing.assert_array_equal(ping.row, [3, 2, 1, 0, 4, 5, 6, 7])


def test_raw_sonar_image_beams_and_range():
    samples = np.array([[1, 10], [2, 20], [3, 30]])  # (samples, beams), near to far
    raw = "marine_acoustic_msgs/msg/RawSonarImage"
    ping = decode_ping(raw, _raw_sonar_image(samples, big=True))
    np.testing.assert_array_equal(ping.row, [3, 2, 1, 10, 20, 30])
    assert ping.slant_resolution == pytest.approx(1500.0 / (2 * 30000.0))
    with pytest.raises(PingFormatError, match="needs 2 beams"):
        decode_ping(raw, _raw_sonar_image(samples, beams=3))
    with pytest.raises(PingFormatError, match="dtype 12"):
        decode_ping(raw, _raw_sonar_image(samples, dtype=12))
    with pytest.raises(PingFormatError, match="holds 12 bytes"):
        decode_ping(raw, _raw_sonar_image(samples, n=4))


def test_sidescan_checks_and_optional_range():
    Sidescan = STORE.types["smarc_msgs/msg/Sidescan"]
    msg = Sidescan(header=header(0), type=0, time=0, frequency_id=0, gain=0, decimation=1,
                   max_duration=0.0, sound_speed=0.0, port_channel=np.array([1, 2], np.uint8),
                   starboard_channel=np.array([3, 4], np.uint8),
                   extra_channel=np.zeros(0, np.uint8))
    ping = decode_ping("smarc_msgs/msg/Sidescan", msg)
    np.testing.assert_array_equal(ping.row, [2, 1, 3, 4])
    assert ping.stamp_ns is None  # a zero stamp: the replayer takes the log time
    assert ping.slant_resolution is None  # no range in the message: the parameter gives it
    msg.starboard_channel = np.array([3], np.uint8)
    with pytest.raises(PingFormatError, match="both must be equal"):
        decode_ping("smarc_msgs/msg/Sidescan", msg)


def test_unknown_types_refused():
    with pytest.raises(PingFormatError, match="not a ping type"):
        decode_ping("std_msgs/msg/Float32", object())
    with pytest.raises(PingFormatError, match="not an altitude type"):
        decode_altitude("sensor_msgs/msg/Image", object(), 1.0)


@pytest.mark.parametrize(
    ("msgtype", "stamped"),
    [("std_msgs/msg/Float32", False), ("std_msgs/msg/Float64", False),
     ("sensor_msgs/msg/Range", True), ("marine_acoustic_msgs/msg/Dvl", True)],
)
def test_altitude_types(msgtype, stamped):
    stamp, value = decode_altitude(msgtype, altitude_msg(msgtype, T, 4.5), 99.0)
    assert value == 4.5
    assert stamp == (pytest.approx(T * 1e-9) if stamped else 99.0)


def test_range_outside_its_limits_is_a_gap():
    msg = altitude_msg("sensor_msgs/msg/Range", T, 150.0)  # max_range 100
    assert math.isnan(decode_altitude("sensor_msgs/msg/Range", msg, 0.0)[1])


def test_xtf_encodings():
    assert xtf_encoding(np.dtype(np.uint16)) == "mono16"
    assert xtf_encoding(np.dtype(np.uint8)) == "mono8"
    with pytest.raises(XtfError, match="no Image encoding"):
        xtf_encoding(np.dtype(np.int32))
