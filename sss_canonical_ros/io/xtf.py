"""eXtended Triton Format (XTF) sidescan files, one ping at a time (docs/spec.md section 2).

The structures are pyxtf's ctypes definitions of the format (file header, channel info, ping
header, ping channel header); the packets are walked here, so that a ping's channels are
matched to the file header's channel info as the format defines it:

- **Which channels are sidescan.** The file header's channel info (``ChanInfo``, as many as the
  header's channel counts add up to) types each channel: port, starboard, bathymetry or
  sub-bottom. The sidescan *pairs* are the k-th port with the k-th starboard channel, in header
  order; a dual-frequency sonar has two pairs. ``pair`` chooses one (0, the first, by default;
  the command-line option is ``--xtf-pair``). Every other channel (bathymetry, sub-bottom, the
  other frequency) is ignored. A header whose sonar channels are all left untyped (type 0 on
  both of the first two) is read as port then starboard, as old recorders wrote it. A file
  with no port/starboard channel is refused: ``holds no sidescan pings``.
- **Which channel of a ping is which.** Each channel of a sonar packet names its channel info
  by ``ChannelNumber`` (matched against the channel infos' ``SubChannelNumber`` when those are
  distinct, else their position); where the numbers of a packet are not distinct or name no
  channel info, the packet's channels are taken in the header's order of sonar channels.
- **Samples.** ``SampleFormat`` (XTF X41: 2 = 4-byte integer, 3 = 2-byte, 5 = IEEE float,
  8 = 1-byte) where it is set and agrees with ``BytesPerSample``, else ``BytesPerSample`` (1, 2
  or 4 bytes, unsigned). ``NumSamples`` of the ping channel header (or the channel info's old
  per-file count where it is 0). IBM floats are refused with that reason.
- **Slant range per ping.** ``SlantRange`` of the port channel; ``slant_resolution`` is that
  over the samples. A change smaller than :data:`SLANT_RANGE_TOLERANCE` (0.1 %, so the slant
  resolution moves by under 0.1 % of a sample) is round-off, not a change: the ping keeps the
  slant range it had. ``first_sample_range`` is ``TimeDelay`` times the ping's
  ``SoundVelocity`` (XTF's one-way sound speed, 750 m/s where unset).
- **A bad ping costs nothing else.** A ping whose slant range is NaN, infinite, zero or
  negative, that has no samples, or whose two sides differ in length or type, is yielded with
  ``bad`` saying why and an empty row; the pings after it are read as usual. Only a fault of
  the file itself (truncated, a packet that does not start with 0xFACE) ends the stream, with
  an :class:`~sss_canonical_ros.errors.XtfError` saying how many pings were read before it.

XTF stores the port channel far to near, so port followed by starboard is a display row.

Signatures::

    read_xtf_header(path) -> XtfHeader          # the channel infos, the sidescan pairs
    read_xtf(path, pair=0) -> Iterator[XtfPing]  # streamed; XtfError on a bad file
"""

from __future__ import annotations

import calendar
import ctypes
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from sss_canonical_ros.errors import XtfError
from sss_canonical_ros.io.formats import InputFormat, sniff

__all__ = [
    "SLANT_RANGE_TOLERANCE",
    "ChannelKind",
    "XtfChannel",
    "XtfHeader",
    "XtfPing",
    "read_xtf",
    "read_xtf_header",
]

#: Relative slant-range change below which a ping keeps the previous ping's slant range.
SLANT_RANGE_TOLERANCE = 1e-3
#: XTF's one-way sound speed where a ping header leaves it unset, m/s.
ONE_WAY_SOUND_SPEED = 750.0

_MAGIC = 0xFACE
_SONAR_PACKET = 0  # XTFHeaderType.sonar
_HEADER_BLOCK = 1024
_MAX_HEADER_BLOCKS = 8  # a file header is at most this many 1024-byte blocks


class ChannelKind(str, Enum):
    """``XTFChanInfo.TypeOfChannel``."""

    SUBBOTTOM = "subbottom"
    PORT = "port"
    STARBOARD = "starboard"
    BATHYMETRY = "bathymetry"
    OTHER = "other"

    def __str__(self) -> str:
        return str(self.value)


_KIND_OF_TYPE = {0: ChannelKind.SUBBOTTOM, 1: ChannelKind.PORT, 2: ChannelKind.STARBOARD,
                 3: ChannelKind.BATHYMETRY}
# SampleFormat (X41) -> sample type; 1 (IBM float) is refused, 0 means "see BytesPerSample".
_SAMPLE_FORMATS: dict[int, np.dtype] = {
    2: np.dtype("<u4"), 3: np.dtype("<u2"), 5: np.dtype("<f4"), 8: np.dtype("u1"),
}
_IBM_FLOAT = 1
_BYTES: dict[int, np.dtype] = {1: np.dtype("u1"), 2: np.dtype("<u2"), 4: np.dtype("<u4")}


@dataclass(frozen=True)
class XtfChannel:
    """One channel info of the file header."""

    number: int  # position in the header's channel infos
    kind: ChannelKind
    sub_channel: int  # SubChannelNumber
    bytes_per_sample: int
    sample_format: int
    frequency_khz: float
    tilt_deg: float  # depression of the beam axis below horizontal; 0 where not recorded
    beam_width_deg: float  # vertical -3 dB beam width; 0 where not recorded
    name: str
    legacy_samples: int = 0  # ChanInfo.Reserved: samples per ping in files before NumSamples

    @property
    def dtype(self) -> np.dtype | None:
        """The sample type, or None where the header gives none this reader knows."""
        fmt = _SAMPLE_FORMATS.get(self.sample_format)
        if fmt is not None and (self.bytes_per_sample in (0, fmt.itemsize)):
            return fmt
        return _BYTES.get(self.bytes_per_sample)


@dataclass(frozen=True)
class XtfHeader:
    """What the file header says: the sonar, its channels, the sidescan pairs."""

    sonar_name: str
    recording_program: str
    channels: tuple[XtfChannel, ...]
    pairs: tuple[tuple[int, int], ...]  # (port, starboard) channel numbers, header order
    size: int = _HEADER_BLOCK  # bytes before the first packet
    nav_lonlat: bool = False  # NavUnits 3: navigation in longitude / latitude

    def describe_channels(self) -> str:
        """``port, starboard, bathymetry`` (the kinds, in header order)."""
        return ", ".join(str(c.kind) for c in self.channels) or "none"

    def geometry(self, pair: int = 0) -> dict[str, float]:
        """The beam geometry the header records for ``pair``: ``depression_deg`` (the tilt)
        and ``beam_width_deg``, each only where both sides record the same positive value."""
        out: dict[str, float] = {}
        port, starboard = (self.channels[i] for i in self.pairs[pair])
        for name, a, b in (("depression_deg", port.tilt_deg, starboard.tilt_deg),
                           ("beam_width_deg", port.beam_width_deg, starboard.beam_width_deg)):
            if math.isfinite(a) and a > 0 and abs(a - b) < 1e-6:
                out[name] = float(a)
        if "depression_deg" in out and out["depression_deg"] > 90:
            del out["depression_deg"]
        if "beam_width_deg" in out and out["beam_width_deg"] >= 180:
            del out["beam_width_deg"]
        return out


@dataclass(frozen=True)
class XtfPing:
    """One sidescan ping of an XTF file.

    ``row`` is ``(2n,)``: the port channel as stored (far to near) then starboard near to far,
    in the file's sample type (uint8, uint16, uint32 or float32); empty for a bad ping, whose
    ``bad`` says why.
    """

    index: int  # 0-based number of this sidescan ping in the file (bad ones counted)
    stamp: float  # s since the epoch (UTC), from the ping header's date and time
    row: np.ndarray
    altitude: float  # m, SensorPrimaryAltitude; NaN where the sonar wrote 0 ("unknown")
    slant_range: float  # m, the port channel's slant range (round-off jitter removed)
    n_samples: int  # samples per channel
    pitch: float = 0.0  # deg, SensorPitch as recorded (XTF: positive nose up; 0 where not)
    # The ping's navigation record (docs/spec.md section 6). x, y are SensorXcoordinate and
    # SensorYcoordinate as recorded: longitude and latitude (deg) when ``nav_lonlat``, else
    # projected metres (easting, northing); NaN where the sonar wrote none (both 0).
    x: float = math.nan
    y: float = math.nan
    nav_lonlat: bool = False  # the file header's NavUnits is 3 (latitude / longitude)
    heading: float = math.nan  # deg clockwise from north, SensorHeading
    roll: float = math.nan  # deg, SensorRoll (XTF: positive rolls to starboard)
    first_sample_range: float = 0.0  # m, TimeDelay x one-way sound speed
    bad: str = ""  # why the ping cannot be used ("" for a good one)
    extra: dict[str, float] = field(default_factory=dict, compare=False, repr=False)

    @property
    def ok(self) -> bool:
        """True for a usable ping."""
        return not self.bad

    @property
    def slant_resolution(self) -> float:
        """Slant range per sample, m: ``slant_range / n_samples`` (NaN for a bad ping)."""
        return self.slant_range / self.n_samples if self.n_samples > 0 else math.nan

    @property
    def stamp_ns(self) -> int:
        """``stamp`` in integer ns, exact (XTF ping times are in hundredths of a second)."""
        return round(self.stamp * 100) * 10_000_000

    @property
    def bytes_per_sample(self) -> int:
        """1, 2 or 4: the sonar's sample size in bytes."""
        return int(self.row.dtype.itemsize)


def _pyxtf() -> Any:  # the module (untyped), imported late: it is slow to import
    import pyxtf

    return pyxtf


def _text(raw: bytes) -> str:
    return raw.split(b"\0", 1)[0].decode("latin-1").strip()


def _parse_header(data: bytes, path: Path) -> XtfHeader:
    x = _pyxtf()
    if len(data) < ctypes.sizeof(x.XTFFileHeader):
        raise XtfError(f"{path} is not an XTF file (shorter than its 1024-byte header)")
    fh = x.XTFFileHeader.from_buffer_copy(data[: ctypes.sizeof(x.XTFFileHeader)])
    if fh.FileFormat != 0x7B:
        raise XtfError(f"{path} is not an XTF file (format byte {fh.FileFormat:#x})")
    n = int(fh.channel_count())
    infos = list(fh.ChanInfo)[: min(n, 6)]
    size = _HEADER_BLOCK
    if n > 6:  # further channel infos follow the first block, 1024 bytes at a time
        info_size = ctypes.sizeof(x.XTFChanInfo)
        for k in range(n - 6):
            at = _HEADER_BLOCK + k * info_size
            if at + info_size > len(data):
                raise XtfError(f"{path} is truncated in its file header ({n} channels)")
            infos.append(x.XTFChanInfo.from_buffer_copy(data[at:at + info_size]))
        size = _HEADER_BLOCK * (1 + math.ceil((n - 6) * info_size / _HEADER_BLOCK))
    channels = tuple(
        XtfChannel(number=i, kind=_KIND_OF_TYPE.get(int(c.TypeOfChannel), ChannelKind.OTHER),
                   sub_channel=int(c.SubChannelNumber), bytes_per_sample=int(c.BytesPerSample),
                   sample_format=int(c.SampleFormat), frequency_khz=float(c.Frequency),
                   tilt_deg=float(c.TiltAngle), beam_width_deg=float(c.BeamWidth),
                   name=_text(bytes(c.ChannelName)), legacy_samples=int(c.Reserved))
        for i, c in enumerate(infos)
    )
    sonar = int(fh.NumberOfSonarChannels)
    if (sonar >= 2 and len(channels) >= 2 and not any(
            c.kind in (ChannelKind.PORT, ChannelKind.STARBOARD) for c in channels)
            and channels[0].kind is channels[1].kind is ChannelKind.SUBBOTTOM):
        # Old recorders leave the types unset (0): the first two sonar channels are the sides.
        channels = (
            XtfChannel(**{**channels[0].__dict__, "kind": ChannelKind.PORT}),
            XtfChannel(**{**channels[1].__dict__, "kind": ChannelKind.STARBOARD}),
            *channels[2:],
        )
    ports = [c.number for c in channels if c.kind is ChannelKind.PORT]
    starboards = [c.number for c in channels if c.kind is ChannelKind.STARBOARD]
    return XtfHeader(sonar_name=_text(bytes(fh.SonarName)),
                     recording_program=_text(bytes(fh.RecordingProgramName)),
                     channels=channels, pairs=tuple(zip(ports, starboards, strict=False)),
                     size=size, nav_lonlat=int(fh.NavUnits) == _NAV_LONLAT)


def read_xtf_header(path: str | Path) -> XtfHeader:
    """The file header of ``path``: its channel infos and sidescan pairs.

    XtfError when the file is missing, not XTF, or has no sidescan channel pair.
    """
    path = Path(path)
    if not path.is_file():
        raise XtfError(f"{path} does not exist or is not a file")
    found = sniff(path)
    if found is not None and found is not InputFormat.XTF:
        raise XtfError(f"{path} is {found.named}, not an XTF file (whose first byte is 0x7B)")
    with path.open("rb") as f:
        data = f.read(_HEADER_BLOCK * _MAX_HEADER_BLOCKS)
    header = _parse_header(data, path)
    if not header.pairs:
        raise XtfError(f"{path} holds no sidescan pings: its header declares no port and "
                       f"starboard channels (channels: {header.describe_channels()})")
    # The first packet starts at the first 1024-byte boundary that holds the magic number.
    for blocks in range(header.size // _HEADER_BLOCK, _MAX_HEADER_BLOCKS + 1):
        at = blocks * _HEADER_BLOCK
        if data[at:at + 2] == _MAGIC.to_bytes(2, "little") or at >= len(data):
            return XtfHeader(**{**header.__dict__, "size": at})
    return header


def _stamp(h: Any) -> float:
    seconds = calendar.timegm((h.Year, h.Month, h.Day, h.Hour, h.Minute, h.Second))
    return float(seconds + h.HSeconds / 100.0)


def _finite_or_zero(value: Any) -> float:
    value = float(value)
    return value if math.isfinite(value) else 0.0


_NAV_LONLAT = 3  # XTFFileHeader.NavUnits: 0 metres, 3 latitude / longitude


def _navigation(header: Any) -> tuple[float, float, float, float]:
    """``(x, y, heading, roll)`` of a ping header; NaN for a missing fix (both coordinates 0)."""
    x = float(getattr(header, "SensorXcoordinate", 0.0))
    y = float(getattr(header, "SensorYcoordinate", 0.0))
    heading = float(getattr(header, "SensorHeading", math.nan))
    roll = float(getattr(header, "SensorRoll", math.nan))
    if (x == 0.0 and y == 0.0) or not (math.isfinite(x) and math.isfinite(y)):
        # No fix: the sonar writes zeros everywhere then, attitude included.
        return math.nan, math.nan, math.nan, math.nan
    return x, y, heading, roll


class _ChannelMap:
    """A packet's channels -> channel infos (see the module docstring)."""

    def __init__(self, header: XtfHeader) -> None:
        subs = [c.sub_channel for c in header.channels]
        self._by_number = ({s: i for i, s in enumerate(subs)} if len(set(subs)) == len(subs)
                           else {i: i for i in range(len(subs))})
        self._sonar_order = [c.number for c in header.channels
                             if c.kind in (ChannelKind.PORT, ChannelKind.STARBOARD)]

    def __call__(self, numbers: list[int]) -> list[int]:
        mapped = [self._by_number.get(n) for n in numbers]
        if None not in mapped and len(set(mapped)) == len(mapped):
            return mapped  # type: ignore[return-value]
        order = self._sonar_order
        return [order[j] if j < len(order) else -1 for j in range(len(numbers))]


class _SlantRange:
    """The slant range per ping, with round-off jitter below the tolerance removed."""

    def __init__(self) -> None:
        self.current = math.nan

    def __call__(self, value: float) -> float:
        if math.isfinite(self.current) and abs(value - self.current) <= (
                SLANT_RANGE_TOLERANCE * self.current):
            return self.current
        self.current = value
        return value


def _samples(info: XtfChannel, dtype: np.dtype | None, body: bytes, at: int,
             n: int) -> np.ndarray | str:
    """``n`` samples of a channel at byte ``at`` of a packet, or why they cannot be read."""
    if info.sample_format == _IBM_FLOAT:
        return "IBM float samples are not supported"
    if dtype is None:
        return (f"{info.bytes_per_sample} bytes per sample (format {info.sample_format}) is "
                f"not a sample type XTF defines")
    samples: np.ndarray = np.frombuffer(body, dtype=dtype, count=n, offset=at).copy()
    return samples


@dataclass
class _Reader:
    path: Path
    header: XtfHeader
    pair: int
    index: int = 0

    def pings(self, f: BinaryIO) -> Iterator[XtfPing]:
        """The pings of the pair, in file order (bad ones with ``bad`` set)."""
        x = _pyxtf()
        ping_size = ctypes.sizeof(x.XTFPingHeader)
        port_no, starboard_no = self.header.pairs[self.pair]
        channel_map = _ChannelMap(self.header)
        slant = _SlantRange()
        for offset, body in self._sonar_packets(f, x):
            if len(body) < ping_size:
                continue
            ph = x.XTFPingHeader.from_buffer_copy(body[:ping_size])
            found = self._channels(x, ph, body, offset, channel_map, (port_no, starboard_no))
            if port_no not in found and starboard_no not in found:
                continue  # another channel's packet (sub-bottom, the other frequency)
            yield self._ping(ph, found, port_no, starboard_no, slant)
            self.index += 1

    def _sonar_packets(self, f: BinaryIO, x: Any) -> Iterator[tuple[int, bytes]]:
        """``(offset, bytes)`` of each sonar packet; XtfError for a packet that is cut short
        or declares more bytes than the file holds (never read or allocated past its end)."""
        start_size = ctypes.sizeof(x.XTFPacketStart)
        offset = self.header.size
        file_size = os.fstat(f.fileno()).st_size
        f.seek(offset)
        while True:
            head = f.read(start_size)
            if not head:
                return
            if len(head) < start_size:
                raise XtfError(f"the file ends inside a packet header at byte {offset}")
            start = x.XTFPacketStart.from_buffer_copy(head)
            if start.MagicNumber != _MAGIC:
                raise XtfError(f"no packet at byte {offset} (magic {start.MagicNumber:#x}, "
                               f"not 0xface)")
            length = int(start.NumBytesThisRecord)
            if length < start_size:
                raise XtfError(f"packet at byte {offset} declares {length} bytes")
            if offset + length > file_size:
                raise XtfError(f"the packet at byte {offset} declares {length} bytes "
                               f"(NumBytesThisRecord), but the file ends at byte {file_size}")
            body = head + f.read(length - start_size)
            if len(body) < length:
                raise XtfError(f"the file ends inside the packet at byte {offset}")
            if start.HeaderType == _SONAR_PACKET:
                yield offset, body
            offset += length

    def _channels(self, x: Any, ph: Any, body: bytes, offset: int, channel_map: _ChannelMap,
                  wanted: tuple[int, int]) -> dict[int, tuple[Any, np.ndarray | str]]:
        """The samples (or why there are none) of the ``wanted`` channels of one sonar packet
        at ``offset``, by channel info index, with their channel headers."""
        chan_size = ctypes.sizeof(x.XTFPingChanHeader)
        channels, length = self.header.channels, len(body)
        at = ctypes.sizeof(x.XTFPingHeader)
        found: dict[int, tuple[Any, np.ndarray | str]] = {}
        numbers: list[int] = []
        for _ in range(int(ph.NumChansToFollow)):
            if at + chan_size > length:
                break
            ch = x.XTFPingChanHeader.from_buffer_copy(body[at:at + chan_size])
            at += chan_size
            numbers.append(int(ch.ChannelNumber))
            # The channel's samples follow its header; their size needs its channel info.
            number = len(numbers) - 1
            mapped = channel_map(numbers)[number]
            info = channels[mapped] if 0 <= mapped < len(channels) else None
            n = int(ch.NumSamples)
            if n == 0 and info is not None and info.legacy_samples > 0 and (
                    at + info.legacy_samples * info.bytes_per_sample <= length):
                n = info.legacy_samples  # old files kept the count in the channel info
            dtype = info.dtype if info is not None else None
            size = n * (dtype.itemsize if dtype is not None else
                        (info.bytes_per_sample if info is not None else 0))
            if at + size > length:
                raise XtfError(f"packet at byte {offset}: channel {number} declares {size} "
                               f"bytes of samples, the packet holds {length - at}")
            if info is not None and mapped in wanted:
                found[mapped] = (ch, _samples(info, dtype, body, at, n))
            at += size
        return found

    def _ping(self, ph: Any, found: dict[int, tuple[Any, np.ndarray | str]], port_no: int,
              starboard_no: int, slant: _SlantRange) -> XtfPing:
        index = self.index
        stamp = _stamp(ph)
        altitude = float(ph.SensorPrimaryAltitude)
        if not (math.isfinite(altitude) and altitude > 0):
            altitude = math.nan  # 0 is the sonar's "unknown"
        pitch = _finite_or_zero(ph.SensorPitch)
        x, y, heading, roll = _navigation(ph)
        nav: dict[str, Any] = dict(x=x, y=y, nav_lonlat=self.header.nav_lonlat,
                                   heading=heading, roll=roll)

        def bad(reason: str) -> XtfPing:
            return XtfPing(index=index, stamp=stamp, row=np.zeros(0, dtype=np.uint8),
                           altitude=altitude, slant_range=math.nan, n_samples=0, pitch=pitch,
                           bad=f"ping {index}: {reason}", **nav)

        if port_no not in found or starboard_no not in found:
            side = "starboard" if port_no in found else "port"
            return bad(f"no {side} channel")
        (pc, port), (_, starboard) = found[port_no], found[starboard_no]
        for side, samples in (("port", port), ("starboard", starboard)):
            if isinstance(samples, str):
                return bad(f"{side}: {samples}")
        assert not isinstance(port, str) and not isinstance(starboard, str)  # told above
        if port.size == 0 or starboard.size == 0:
            return bad(f"no samples (port {port.size}, starboard {starboard.size})")
        if port.shape != starboard.shape or port.dtype != starboard.dtype:
            return bad(f"port has {port.size} samples of {port.dtype}, starboard "
                       f"{starboard.size} of {starboard.dtype}; a ping needs two equal sides")
        value = float(pc.SlantRange)
        if not (math.isfinite(value) and value > 0):
            return bad(f"slant range {value!r} m is not a positive number")
        speed = float(ph.SoundVelocity)
        speed = speed if math.isfinite(speed) and speed > 0 else ONE_WAY_SOUND_SPEED
        delay = float(pc.TimeDelay)
        r0 = delay * speed if math.isfinite(delay) and delay > 0 else 0.0
        return XtfPing(index=index, stamp=stamp, row=np.concatenate([port, starboard]),
                       altitude=altitude, slant_range=slant(value), n_samples=int(port.size),
                       pitch=pitch, first_sample_range=r0, **nav)


def read_xtf(path: str | Path, pair: int = 0) -> Iterator[XtfPing]:
    """The sidescan pings of one channel pair of an XTF file, streamed (read as the iterator
    advances); bad pings are yielded with ``bad`` set (see the module docstring).

    XtfError, before the first ping, for a missing or non-XTF file, one without sidescan or a
    ``pair`` it does not have; during the stream for a truncated or corrupt file, saying how
    many pings were read before the fault; at the end when no ping held the pair's channels.
    """
    path = Path(path)
    header = read_xtf_header(path)
    if isinstance(pair, bool) or not isinstance(pair, int) or not (
            0 <= pair < len(header.pairs)):
        raise XtfError(f"{path} has {len(header.pairs)} sidescan channel pair(s) "
                       f"(channels: {header.describe_channels()}); --xtf-pair must be 0 to "
                       f"{len(header.pairs) - 1}, got {pair!r}")
    reader = _Reader(path, header, pair)
    with path.open("rb") as f:
        try:
            yield from reader.pings(f)
        except XtfError as e:
            raise XtfError(f"{path} is truncated or corrupt after {reader.index} pings: "
                           f"{e}") from e
    if reader.index == 0:
        raise XtfError(f"{path} holds no sidescan pings (its channels: "
                       f"{header.describe_channels()}; no sonar packet holds pair {pair})")
