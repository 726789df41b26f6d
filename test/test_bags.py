"""io/bags.py: the MCAP/zstd writer and the reader for every bag form."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from bagfactory import EXTRA_TYPES, STORE, header

from sss_canonical_ros.errors import BagError
from sss_canonical_ros.io.bags import BagWriter, open_bag
from sss_canonical_ros.io.pings import canonical_image_fields, image_to_ping


def _write_some(path, n=5):
    with BagWriter(path) as bag:
        for i in range(n):
            row = np.arange(8, dtype=np.float32) * i
            fields = canonical_image_fields(row)
            bag.write_image("/sss/canonical", 1000 + i, 2000 + i, "sss", fields)
            bag.write_float32("/altitude", 1000 + i, 1.5 * i)
    return path


def test_writer_makes_mcap_zstd_and_round_trips(tmp_path):
    path = _write_some(tmp_path / "b")
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap" and meta["message_count"] == 10
    from mcap.reader import make_reader

    with open(path / "b.mcap", "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert chunks and {c.compression for c in chunks} == {"zstd"}
    with open_bag(path) as bag:
        assert bag.recovered is None
        assert {t: (i.msgtype, i.count) for t, i in bag.topics.items()} == {
            "/sss/canonical": ("sensor_msgs/msg/Image", 5),
            "/altitude": ("std_msgs/msg/Float32", 5),
        }
        msgs = list(bag.messages(["/sss/canonical", "/altitude"]))
    assert [m.log_time_ns for m in msgs] == sorted(m.log_time_ns for m in msgs)
    images = [m for m in msgs if m.topic == "/sss/canonical"]
    assert images[3].message.header.stamp.nanosec == 2003
    np.testing.assert_array_equal(image_to_ping(images[3].message), np.arange(8) * 3.0)
    assert [m.message.data for m in msgs if m.topic == "/altitude"][2] == 3.0


def test_writer_refuses_existing_path(tmp_path):
    path = _write_some(tmp_path / "b")
    with pytest.raises(BagError, match="exists; refusing"):
        BagWriter(path)
    (tmp_path / "file").write_text("x")
    with pytest.raises(BagError, match="exists"):
        BagWriter(tmp_path / "file")
    with BagWriter(path, overwrite=True) as bag:
        bag.write_float32("/altitude", 1, 2.0)
    with open_bag(path) as b:
        assert b.topics["/altitude"].count == 1 and "/sss/canonical" not in b.topics


def test_writer_keeps_a_valid_bag_when_the_block_fails(tmp_path):
    path = tmp_path / "b"
    with pytest.raises(RuntimeError), BagWriter(path) as bag:
        for i in range(3):
            bag.write_float32("/altitude", 10 + i, float(i))
        raise RuntimeError("the caller failed")
    with open_bag(path) as b:
        assert b.recovered is None
        assert [m.message.data for m in b.messages(["/altitude"])] == [0.0, 1.0, 2.0]


def test_writer_carries_definitions_of_extra_types(tmp_path):
    path = tmp_path / "b"
    Sidescan = STORE.types["smarc_msgs/msg/Sidescan"]
    samples = np.arange(4, dtype=np.uint8)
    msg = Sidescan(header=header(5), type=1, time=2, frequency_id=0, gain=3, decimation=1,
                   max_duration=0.04, sound_speed=1500.0, port_channel=samples,
                   starboard_channel=samples, extra_channel=np.zeros(0, np.uint8))
    with BagWriter(path, extra_types=EXTRA_TYPES) as bag:
        bag.write("/sss", "smarc_msgs/msg/Sidescan", msg, 5)
    # A reader that knows only the bag: the type comes from the definition it carries.
    with open_bag(path) as b:
        (m,) = list(b.messages(["/sss"]))
    assert m.message.max_duration == pytest.approx(0.04)
    assert list(m.message.port_channel) == [0, 1, 2, 3]


def test_unknown_type_refused(tmp_path):
    with BagWriter(tmp_path / "b") as bag, pytest.raises(BagError, match="unknown"):
        bag.write("/x", "smarc_msgs/msg/Sidescan", object(), 1)


def test_reader_recovers_a_bag_cut_between_chunks(tmp_path):
    path = tmp_path / "b"
    with BagWriter(path) as bag:
        for i in range(600):  # 600 x 4 kB: three chunks of 1 MB
            bag.write_image("/sss/raw", i, i, "s", canonical_image_fields(np.random.rand(1000)))
    mcap = path / "b.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: int(len(data) * 0.8)])
    with open_bag(path) as b:
        assert b.recovered and "index is missing" in b.recovered
        got = []
        with pytest.raises(BagError, match=r"truncated or corrupt after \d+ messages"):
            for m in b.messages(["/sss/raw"]):
                got.append(m.log_time_ns)
    assert 200 <= len(got) < 600 and got == list(range(len(got)))


def test_reader_errors(tmp_path):
    with pytest.raises(BagError, match="does not exist"), open_bag(tmp_path / "none"):
        pass
    (tmp_path / "x.bag2").write_text("")
    with pytest.raises(BagError, match="matches no known format"), open_bag(tmp_path / "x.bag2"):
        pass
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="without metadata.yaml"), open_bag(tmp_path / "empty"):
        pass
