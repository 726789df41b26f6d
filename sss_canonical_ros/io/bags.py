"""rosbag2 folders and bare ``.mcap`` files, read and written through rosbags.

Reading: :func:`open_bag` opens a rosbag2 folder (sqlite3 or MCAP storage) or a bare ``.mcap``
file with ``rosbags.highlevel.AnyReader``, which registers every message type from the
definitions the bag carries (so ``smarc_msgs`` or ``marine_acoustic_msgs`` need no package);
bags without definitions fall back to the ROS 2 Jazzy type store. An MCAP file whose index is
missing (a recording that crashed, a copy cut short) is read instead as a stream of records
(``mcap``'s StreamReader) up to where it ends; either way messages are decoded by the rosbags
type store, one decoding path for all.

Writing: :class:`BagWriter` makes a NEW rosbag2 folder with MCAP storage and zstd chunk
compression. Leaving the ``with`` block by an exception still closes the bag, so what was
written up to then stays a valid, readable bag. While a bag is open its folder holds a marker
file :data:`INCOMPLETE_MARKER`, written first and removed once ``metadata.yaml`` and the MCAP
summary are written: a bag whose writer was killed (SIGKILL, power loss) or could not close it
(a full disk) is recognisable as partial, and still readable up to where it stops.

**Overwrite removes only what this package wrote.** An existing path is refused unless
``overwrite=True``, and even then :func:`check_overwritable` must pass: the path must be a
rosbag2 folder holding nothing but ``metadata.yaml`` (a rosbag2 one), storage files
(``*.mcap``, ``*.db3`` and their ``-wal``/``-shm``/``.zstd`` companions) and the marker, or an
empty folder. A regular file, a symlink, a folder with any other file or a sub-folder (a user's
``NOTES.txt``, ``thesis.tex``, ``figures/``) is refused with the reason and left untouched.
Write errors (a full disk) become a one-line :class:`~sss_canonical_ros.errors.BagError`.

>>> import tempfile
>>> import numpy as np
>>> from pathlib import Path
>>> from sss_canonical_ros.io.bags import BagWriter
>>> from sss_canonical_ros.io.pings import canonical_image_fields
>>> path = Path(tempfile.mkdtemp()) / "out_bag"
>>> fields = canonical_image_fields(np.zeros(8, np.float32))   # height, width, encoding, ...
>>> with BagWriter(path, overwrite=False) as bag:
...     bag.write_image("/sss/canonical", 1_000, 1_000, "sss", fields)
...     bag.write_float32("/altitude", 1_000, 4.7)
...     bag.write("/depth", "std_msgs/msg/Float64",                 # any typestore message
...               bag.make("std_msgs/msg/Float64", data=12.5), 1_000)
>>> (path / "metadata.yaml").is_file()
True

Signatures::

    BagWriter(path, *, overwrite=False, extra_types=None)   # extra_types: {msgtype: .msg text}
    BagWriter.write_image(topic, log_time_ns, stamp_ns, frame_id, fields) -> None
    BagWriter.write_float32(topic, log_time_ns, value) -> None
    BagWriter.write(topic, msgtype, message, log_time_ns) -> None
    BagWriter.make(msgtype, **fields) -> message object of the writer's type store
    BagWriter.count -> int (messages written)

    with open_bag(path) as bag:             # BagError if it cannot be opened
        bag.topics -> {topic: TopicInfo(topic, msgtype, count)}
        bag.messages(topics) -> Iterator[BagMessage(topic, msgtype, log_time_ns, message, error)]
        bag.raw_messages(topics) -> Iterator[RawMessage(topic, msgtype, log_time_ns, data)]
"""

from __future__ import annotations

import functools
import shutil
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from sss_canonical_ros.errors import BagError, SssCanonicalError, os_error_line
from sss_canonical_ros.files import FileFormat, FileKind, check_output, check_regular_input
from sss_canonical_ros.io.formats import InputFormat, UnreadableInputError, input_format, sniff

__all__ = [
    "BAG_FOLDER",
    "BagMessage",
    "BagReader",
    "BagWriter",
    "INCOMPLETE_MARKER",
    "RawMessage",
    "ZSTD_LEVEL",
    "check_overwritable",
    "TopicInfo",
    "open_bag",
]


#: zstd level of the chunks BagWriter writes.
ZSTD_LEVEL = 1


def _zstd() -> Any:  # the module (untyped), where the Python version keeps it
    try:
        from compression import zstd  # type: ignore[import-not-found]  # Python >= 3.14
    except ImportError:
        from backports import zstd  # what rosbags itself uses before 3.14
    return zstd


def _typestore(extra_types: Mapping[str, str] | None = None) -> Any:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    if extra_types:
        types: dict[str, Any] = {}
        for name, text in extra_types.items():
            types.update(get_types_from_msg(text, name))
        store.register(types)
    return store


# -- writing -------------------------------------------------------------------------------


#: Written into a bag folder first and removed when the bag is closed (see the module docstring).
INCOMPLETE_MARKER = "INCOMPLETE"
_MARKER_TEXT = (
    "This rosbag2 folder is being written by sss_canonical_ros, or its writer was stopped before\n"
    "it could close it (killed, or the disk was full): metadata.yaml and the MCAP summary may be\n"
    "missing. It is readable up to where it stops; --overwrite may replace it.\n"
)
_STORAGE_SUFFIXES = (".mcap", ".db3", ".db3-wal", ".db3-shm", ".mcap.zstd", ".db3.zstd")
#: A rosbag2 metadata.yaml larger than this is not one (read no more of it).
MAX_METADATA_BYTES = 16 * 1024 * 1024


def check_overwritable(path: Path) -> None:
    """BagError with the reason unless ``path`` is a bag folder this package may replace
    (the module docstring says which); the path is not modified."""
    path = Path(path)
    if path.is_symlink():
        raise BagError(f"{path} is a symbolic link; refusing to delete it for --overwrite")
    if not path.is_dir():
        kind = "a file" if path.is_file() else "not a folder"
        raise BagError(f"{path} is {kind}, not a bag folder; refusing to delete it for "
                       f"--overwrite")
    entries = sorted(path.iterdir())
    names = {e.name for e in entries}
    for e in entries:
        if e.is_dir() and not e.is_symlink():
            raise BagError(f"{path} holds a folder {e.name}/, so it is not only a bag; refusing "
                           f"to delete it for --overwrite")
        if e.name not in ("metadata.yaml", INCOMPLETE_MARKER) and not e.name.endswith(
                _STORAGE_SUFFIXES):
            raise BagError(f"{path} holds {e.name}, which is not a bag file; refusing to delete "
                           f"it for --overwrite (move it away first)")
    if "metadata.yaml" in names:
        if not _is_rosbag2_metadata(path / "metadata.yaml"):
            raise BagError(f"{path}/metadata.yaml is not a rosbag2 bag's; refusing to delete "
                           f"{path} for --overwrite")
    elif entries and INCOMPLETE_MARKER not in names:
        raise BagError(f"{path} has neither a metadata.yaml nor an {INCOMPLETE_MARKER} marker, "
                       f"so it is not a bag this package wrote; refusing to delete it")


def _is_rosbag2_metadata(path: Path) -> bool:
    import stat

    try:
        st = path.stat()
        if not stat.S_ISREG(st.st_mode) or st.st_size > MAX_METADATA_BYTES:
            return False
        with open(path, "rb") as f:
            head = f.read(4096)
    except OSError:
        return False
    return b"rosbag2_bagfile_information" in head


#: A bag folder, as ``--overwrite`` knows one it may replace (:func:`check_overwritable`).
BAG_FOLDER = FileFormat(FileKind.FOLDER, name="bag folder", replaceable=check_overwritable)


def _remove_for_overwrite(path: Path) -> None:
    check_overwritable(path)
    shutil.rmtree(path)


class BagWriter:
    """A new rosbag2 folder, MCAP storage, zstd-compressed chunks; a context manager.

    Args:
        path: the folder to create (it must not exist unless ``overwrite``).
        overwrite: replace an existing bag (or file) at ``path``.
        extra_types: message types not in the ROS 2 Jazzy store, ``{msgtype: .msg text}``;
            their definitions are written into the bag so any reader can decode them.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        overwrite: bool = False,
        extra_types: Mapping[str, str] | None = None,
    ) -> None:
        self.path = Path(path)
        check_output(self.path, overwrite, BAG_FOLDER, BagError)
        if self.path.exists() or self.path.is_symlink():
            _remove_for_overwrite(self.path)
        self._store = _typestore(extra_types)
        self._writer: Any = None  # rosbags' Writer, once open
        self._connections: dict[tuple[str, str], object] = {}
        self.count = 0

    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        # Close (not abort) on errors too: the messages written so far stay a readable bag.
        self.close()

    def open(self) -> None:
        """Create the folder and start the MCAP file."""
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
        from rosbags.rosbag2.errors import WriterError

        try:
            writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            writer.open()
            (self.path / INCOMPLETE_MARKER).write_text(_MARKER_TEXT)
        except (WriterError, OSError) as e:
            raise BagError(f"cannot create bag {self.path}: {_one_line(e)}") from None
        storage: Any = writer.storage
        if getattr(storage, "compression", None) == "zstd" and hasattr(storage, "compressor"):
            # rosbags compresses chunks at zstd's default level 3; level 1 is twice as fast on
            # sonar rows for about 5 % more bytes, and replay is CPU-bound.
            storage.compressor = functools.partial(_zstd().compress, level=ZSTD_LEVEL)
        self._writer = writer

    def set_custom_data(self, key: str, value: str) -> None:
        """A ``custom_data`` entry of the bag's ``metadata.yaml`` (rosbag2 metadata v6+)."""
        if self._writer is None:
            raise BagError(f"{self.path} is not open")
        self._writer.set_custom_data(key, value)

    def close(self) -> None:
        """Write the MCAP summary and ``metadata.yaml``; safe to call twice."""
        writer, self._writer = self._writer, None
        if writer is not None:
            try:
                writer.close()
                (self.path / INCOMPLETE_MARKER).unlink(missing_ok=True)
            except OSError as e:  # a full disk: the marker stays, the bag is partial
                raise BagError(f"cannot close bag {self.path} (left partial, marked "
                               f"{INCOMPLETE_MARKER}): {_os_line(e)}") from None

    def make(self, msgtype: str, **fields: object) -> Any:
        """A message of ``msgtype`` from this writer's type store."""
        return self._store.types[msgtype](**fields)

    def _connection(self, topic: str, msgtype: str) -> object:
        key = (topic, msgtype)
        conn = self._connections.get(key)
        if conn is None:
            if self._writer is None:
                raise BagError(f"bag {self.path} is not open")
            if msgtype not in self._store.types:
                raise BagError(f"message type {msgtype} is unknown; pass its definition")
            conn = self._writer.add_connection(topic, msgtype, typestore=self._store)
            self._connections[key] = conn
        return conn

    def write(self, topic: str, msgtype: str, message: object, log_time_ns: int) -> None:
        """Serialise ``message`` (CDR) and write it on ``topic`` at ``log_time_ns``."""
        conn = self._connection(topic, msgtype)
        data = self._store.serialize_cdr(message, msgtype)
        try:
            self._writer.write(conn, int(log_time_ns), data)
        except OSError as e:
            raise BagError(f"cannot write bag {self.path} after {self.count} messages: "
                           f"{_os_line(e)}") from None
        self.count += 1

    def header(self, stamp_ns: int, frame_id: str) -> object:
        """A ``std_msgs/msg/Header``."""
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        stamp = self.make("builtin_interfaces/msg/Time", sec=sec, nanosec=nanosec)
        return self.make("std_msgs/msg/Header", stamp=stamp, frame_id=frame_id)

    def write_image(
        self,
        topic: str,
        log_time_ns: int,
        stamp_ns: int,
        frame_id: str,
        fields: Mapping[str, Any],
    ) -> None:
        """A ``sensor_msgs/msg/Image`` from ``fields`` (height, width, encoding, is_bigendian,
        step, data as bytes or a uint8 array) and a header at ``stamp_ns``."""
        data = fields["data"]
        data = (
            data.view(np.uint8).reshape(-1)
            if isinstance(data, np.ndarray)
            else np.frombuffer(data, dtype=np.uint8)
        )
        msg = self.make(
            "sensor_msgs/msg/Image",
            header=self.header(stamp_ns, frame_id),
            height=int(fields["height"]),
            width=int(fields["width"]),
            encoding=str(fields["encoding"]),
            is_bigendian=int(bool(fields["is_bigendian"])),
            step=int(fields["step"]),
            data=data,
        )
        self.write(topic, "sensor_msgs/msg/Image", msg, log_time_ns)

    def write_float32(self, topic: str, log_time_ns: int, value: float) -> None:
        """A ``std_msgs/msg/Float32`` (headerless: readers stamp it with ``log_time_ns``)."""
        msg = self.make("std_msgs/msg/Float32", data=float(value))
        self.write(topic, "std_msgs/msg/Float32", msg, log_time_ns)


    def _pose(self, x: float, y: float, z: float, quaternion: tuple[float, ...]) -> object:
        qx, qy, qz, qw = (float(v) for v in quaternion)
        return self.make(
            "geometry_msgs/msg/Pose",
            position=self.make("geometry_msgs/msg/Point", x=float(x), y=float(y), z=float(z)),
            orientation=self.make("geometry_msgs/msg/Quaternion", x=qx, y=qy, z=qz, w=qw),
        )

    def write_pose_stamped(self, topic: str, log_time_ns: int, stamp_ns: int, frame_id: str,
                           x: float, y: float, quaternion: tuple[float, ...],
                           z: float = 0.0) -> None:
        """A ``geometry_msgs/msg/PoseStamped``; ``quaternion`` is ``(x, y, z, w)``."""
        msg = self.make("geometry_msgs/msg/PoseStamped", header=self.header(stamp_ns, frame_id),
                        pose=self._pose(x, y, z, quaternion))
        self.write(topic, "geometry_msgs/msg/PoseStamped", msg, log_time_ns)

    def write_odometry(self, topic: str, log_time_ns: int, stamp_ns: int, frame_id: str,
                       child_frame_id: str, x: float, y: float, quaternion: tuple[float, ...],
                       z: float = 0.0) -> None:
        """A ``nav_msgs/msg/Odometry`` with the pose (zero covariance and twist)."""
        zero3 = self.make("geometry_msgs/msg/Vector3", x=0.0, y=0.0, z=0.0)
        pose = self.make("geometry_msgs/msg/PoseWithCovariance",
                         pose=self._pose(x, y, z, quaternion),
                         covariance=np.zeros(36, dtype=np.float64))
        twist = self.make("geometry_msgs/msg/TwistWithCovariance",
                          twist=self.make("geometry_msgs/msg/Twist", linear=zero3, angular=zero3),
                          covariance=np.zeros(36, dtype=np.float64))
        msg = self.make("nav_msgs/msg/Odometry", header=self.header(stamp_ns, frame_id),
                        child_frame_id=child_frame_id, pose=pose, twist=twist)
        self.write(topic, "nav_msgs/msg/Odometry", msg, log_time_ns)


# -- reading -------------------------------------------------------------------------------


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag: its message type and how many messages it holds."""

    topic: str
    msgtype: str
    count: int


@dataclass(frozen=True)
class RawMessage:
    """One message as stored: its serialized bytes (CDR with its encapsulation header)."""

    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes


@dataclass(frozen=True)
class BagMessage:
    """One message read: ``message`` is the decoded object, or None when it would not decode
    (``error`` then says why)."""

    topic: str
    msgtype: str
    log_time_ns: int
    message: object | None
    error: str | None = None


class BagReader:
    """An open bag (use :func:`open_bag`): its topics and a stream of decoded messages.

    ``recovered`` is None for an intact bag; for an MCAP file whose index (summary, footer)
    is missing, as after a crash or a cut copy, it says so: the messages are then read in
    file order up to where the file ends, and :meth:`messages` raises BagError there.
    """

    def __init__(self, path: Path, backend: _AnyBackend | _McapStreamBackend) -> None:
        self.path = path
        self._backend = backend
        self.recovered = getattr(backend, "recovered", None)
        self.read_count = 0  # messages read so far on the topics asked for

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """``{topic: TopicInfo}`` for every topic of the bag."""
        return dict(self._backend.topics)

    def describe(self) -> str:
        """``/topic (type, N messages), ...`` for error messages."""
        infos = self.topics.values()
        return ", ".join(f"{t.topic} ({t.msgtype}, {t.count})" for t in infos) or "no topics"

    def messages(self, topics: Iterable[str]) -> Iterator[BagMessage]:
        """Messages on ``topics`` in log-time order, decoded one at a time (never all at once).

        A message that will not decode is yielded with ``error`` set; a storage that fails (a
        truncated or corrupt file) raises :class:`BagError` saying how many were read. So does
        a storage that ends quietly with fewer messages than the bag declares on ``topics``
        (``metadata.yaml``'s message counts, or the MCAP summary's of a bare ``.mcap``): a
        corrupt chunk, a sqlite3 topics table at odds with the metadata, never a silent loss.
        """
        deserialize = self._backend.deserialize
        for m in self.raw_messages(topics):
            try:
                msg = deserialize(m.data, m.msgtype)
            except Exception as e:  # a corrupt payload: that message only
                yield BagMessage(m.topic, m.msgtype, m.log_time_ns, None, _one_line(e))
                continue
            yield BagMessage(m.topic, m.msgtype, m.log_time_ns, msg)

    def raw_messages(self, topics: Iterable[str]) -> Iterator[RawMessage]:
        """As :meth:`messages`, undecoded: each message's serialized bytes (CDR, as recorded,
        what a ROS publisher sends), with the same checks of the storage."""
        wanted = set(topics)
        declared = sum(t.count for name, t in self._backend.topics.items() if name in wanted)
        start = self.read_count
        it = self._backend.raw_messages(wanted)
        while True:
            try:
                topic, msgtype, log_time, raw = next(it)
            except StopIteration:
                read = self.read_count - start
                if read < declared:
                    where = "its MCAP summary" if self.path.is_file() else "its metadata.yaml"
                    raise BagError(
                        f"{self.path} is incomplete: {where} declares {declared} messages on "
                        f"{', '.join(sorted(wanted))}, but only {read} could be read "
                        f"({declared - read} lost)"
                    ) from None
                return
            except Exception as e:  # rosbags, sqlite3, mcap and zstd each have their own
                why = _one_line(e)
                if self.recovered:
                    why = f"the file ends mid-record ({why}) and {self.recovered.split(';')[0]}"
                raise BagError(
                    f"{self.path} is truncated or corrupt after {self.read_count} messages: {why}"
                ) from e
            self.read_count += 1
            yield RawMessage(topic, msgtype, log_time, raw)


def _os_line(e: OSError) -> str:
    return os_error_line(e)


def _one_line(e: BaseException) -> str:
    text = " ".join(str(e).split()) or type(e).__name__
    return text if len(text) < 300 else text[:297] + "..."


class _AnyBackend:
    """An intact bag through rosbags' AnyReader (types from the bag's own definitions)."""

    def __init__(self, path: Path, storage_suffix: str = "") -> None:
        from rosbags.highlevel import AnyReader

        # rosbags tells a bare storage file by its name: one told by its content
        # (io.formats) but named otherwise is opened through a link of the right name.
        self._alias: Path | None = None
        if storage_suffix and path.is_file() and path.suffix != storage_suffix:
            import tempfile

            self._alias = Path(tempfile.mkdtemp(prefix="sss-bag-"))
            link = self._alias / f"{path.stem or 'input'}{storage_suffix}"
            link.symlink_to(path.resolve())
            path = link
        try:
            self._reader = AnyReader([path], default_typestore=_typestore())
            self._reader.open()
        except BaseException:
            self._drop_alias()
            raise
        self.topics: dict[str, TopicInfo] = {}
        for conn in self._reader.connections:
            prev = self.topics.get(conn.topic)
            count = conn.msgcount + (prev.count if prev else 0)
            self.topics[conn.topic] = TopicInfo(conn.topic, conn.msgtype, count)

    def raw_messages(self, topics: set[str]) -> Iterator[tuple[str, str, int, bytes]]:
        conns = [c for c in self._reader.connections if c.topic in topics]
        if conns:
            for conn, log_time, raw in self._reader.messages(connections=conns):
                yield conn.topic, conn.msgtype, log_time, raw

    def deserialize(self, raw: bytes, msgtype: str) -> object:
        return self._reader.deserialize(raw, msgtype)

    def close(self) -> None:
        try:
            self._reader.close()
        finally:
            self._drop_alias()

    def _drop_alias(self) -> None:
        if self._alias is not None:
            shutil.rmtree(self._alias, ignore_errors=True)
            self._alias = None


class _McapStreamBackend:
    """An MCAP file without its index, read as a stream of records up to where it ends.

    A first pass collects the schemas, channels and message counts (the topics); the second
    pass yields the messages. Types come from the schemas the file carries, as in AnyReader.
    """

    def __init__(self, files: list[Path], reason: str) -> None:
        self.files = files
        self.recovered = f"its index is missing ({reason}); read up to where it ends"
        self._store = _typestore()
        self._schemas: dict[tuple[int, int], str] = {}  # (file, schema id) -> msgtype
        self._channels: dict[tuple[int, int], tuple[str, str]] = {}  # -> (topic, msgtype)
        self.topics: dict[str, TopicInfo] = {}
        counts: dict[str, int] = {}
        types: dict[str, Any] = {}
        try:
            for key, record in self._records():
                self._note(key, record, types, counts)
        except Exception:  # the cut: the second pass reports it, after the messages before it
            pass
        if types:
            self._store.register(types)
        for topic, msgtype in {v for v in self._channels.values()}:
            self.topics[topic] = TopicInfo(topic, msgtype, counts.get(topic, 0))

    def _records(self) -> Iterator[tuple[int, object]]:
        from mcap.stream_reader import StreamReader

        for i, file in enumerate(self.files):
            with open(file, "rb") as f:
                for record in StreamReader(f, skip_magic=False, emit_chunks=False).records:
                    yield i, record

    def _note(self, i: int, record: object, types: dict[str, Any],
              counts: dict[str, int]) -> None:
        from mcap.records import Channel, Message, Schema
        from rosbags.typesys import get_types_from_msg

        if isinstance(record, Schema):
            self._schemas[(i, record.id)] = record.name
            if record.encoding == "ros2msg" and record.name not in self._store.types:
                text = record.data.decode()
                sep = "=" * 80 + "\n"
                parts = text.split(sep)
                types.update(get_types_from_msg(parts[0], record.name))
                for part in parts[1:]:
                    head, _, body = part.partition("\n")
                    name = head.removeprefix("MSG: ").strip()
                    if "/msg/" not in name:
                        name = name.replace("/", "/msg/", 1)
                    if name not in self._store.types:
                        types.update(get_types_from_msg(body, name))
        elif isinstance(record, Channel):
            name = self._schemas.get((i, record.schema_id), "")
            self._channels[(i, record.id)] = (record.topic, name)
        elif isinstance(record, Message):
            topic = self._channels.get((i, record.channel_id), ("", ""))[0]
            counts[topic] = counts.get(topic, 0) + 1

    def raw_messages(self, topics: set[str]) -> Iterator[tuple[str, str, int, bytes]]:
        from mcap.records import Message

        for i, record in self._records():
            if isinstance(record, Message):
                topic, msgtype = self._channels.get((i, record.channel_id), ("", ""))
                if topic in topics:
                    yield topic, msgtype, record.log_time, record.data

    def deserialize(self, raw: bytes, msgtype: str) -> object:
        return self._store.deserialize_cdr(raw, msgtype)

    def close(self) -> None:
        pass


def _mcap_files(path: Path) -> list[Path]:
    if path.is_file():
        return [path] if _is_mcap(path) else []
    return sorted(f for f in path.iterdir() if f.suffix.lower() == ".mcap" and f.is_file())


class _OpenBag:
    def __init__(self, path: Path) -> None:
        self.path = path
        self._backend: Any = None

    def __enter__(self) -> BagReader:
        path = self.path
        if not path.exists():
            raise BagError(f"{path} does not exist")
        _check_readable(path)
        suffix = _storage_suffix(path)
        try:
            self._backend = _AnyBackend(path, suffix)
        except Exception as e:
            files = _mcap_files(path)
            if not files or not _is_mcap(files[0]):
                raise BagError(f"cannot open bag {path}: {_one_line(e)}") from e
            self._backend = _McapStreamBackend(files, _one_line(e))
        return BagReader(path, self._backend)

    def __exit__(self, *exc: object) -> None:
        if self._backend is not None:
            try:
                self._backend.close()
            except Exception:  # closing a corrupt file must not hide the first error
                pass
            self._backend = None


def _storage_suffix(path: Path) -> str:
    """The storage file name suffix rosbags needs for a bare ``path`` ("" for a folder), told
    by its content (io.formats); a folder without ``metadata.yaml`` nor storage files of its
    own, and any other input, is refused with what it is and what is read."""
    try:
        if path.is_dir():
            if sniff(path) is None and not _mcap_files(path):
                input_format(path)  # refuses, saying metadata.yaml is missing
            return ""
        kind = input_format(path)
    except UnreadableInputError as e:
        raise BagError(str(e)) from None
    if not kind.is_bag:
        raise BagError(f"{path} is {kind.named}, not a rosbag2 bag or MCAP file")
    return ".mcap" if kind is InputFormat.MCAP else ".db3"


def _check_readable(path: Path) -> None:
    """Refuse, without opening them, inputs that would block or never end: a FIFO, a device
    or socket as the bag or as any file of a bag folder (``metadata.yaml`` a symlink to
    ``/dev/zero``), and a ``metadata.yaml`` beyond :data:`MAX_METADATA_BYTES`."""
    try:
        if not path.is_dir():
            check_regular_input(path, "bag")
            return
        for entry in path.iterdir():
            if entry.name == "metadata.yaml" or entry.name.endswith(_STORAGE_SUFFIXES):
                st = check_regular_input(entry, "bag file")
                if entry.name == "metadata.yaml" and st.st_size > MAX_METADATA_BYTES:
                    raise BagError(f"{entry} is {st.st_size} bytes, more than a rosbag2 "
                                   f"metadata.yaml may have ({MAX_METADATA_BYTES})")
    except BagError:
        raise
    except SssCanonicalError as e:
        raise BagError(str(e)) from None


def _is_mcap(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            return f.read(8) == b"\x89MCAP0\r\n"
    except OSError:
        return False


def open_bag(path: str | Path) -> _OpenBag:
    """``with open_bag(path) as bag:``, a :class:`BagReader` for a rosbag2 folder or ``.mcap``.

    Opens read-only; the input is never modified. BagError when it cannot be opened.
    """
    return _OpenBag(Path(path))
