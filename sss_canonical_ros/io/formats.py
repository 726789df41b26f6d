"""What an input is, told from its content: the one place every reader asks (docs/spec.md
section 4).

:func:`sniff` reads at most the first :data:`SNIFF_BYTES` of a file (never a FIFO or a device:
those are refused unopened) and knows:

- the formats read here: a **rosbag2 folder** (a folder holding ``metadata.yaml``), an
  **MCAP** file (magic ``\\x89MCAP0\\r\\n``), a rosbag2 **sqlite3** storage file (``SQLite
  format 3\\0``) and an **XTF** file (the file header's first byte, ``FileFormat``, is 0x7B);
- formats of other sidescans, named so that the user learns what the file is, not read:
  Lowrance SLG / SL2 / SL3 (a little-endian ``uint16`` format 1, 2 or 3, a hardware version
  0-2 and a block size), Humminbird SON (each ping record starts ``C0 DE AB 21``), DAT (a small
  file starting 0xC1 or 0xC3), IDX (no magic: an ``.idx`` of 8-byte big-endian (time, offset)
  records whose first offset is 0), EdgeTech JSF (the 16-byte message header's marker 0x1601,
  little-endian), Klein SDF (the page marker ``FF FF FF FF`` then a page version 3000-5999) and
  Garmin RSD (the file header's magic 0xD9264B7C, little-endian, in its first bytes).

Content wins over the name; the extension (any case) is used only where the content is not
recognised (an empty or damaged file then gets its reader's own error). :func:`input_format`
refuses, in one line, what this version does not read::

    survey.sl2 is a Lowrance SL2 log: not read by this version (formats read: ...)

>>> import pathlib, tempfile
>>> p = pathlib.Path(tempfile.mkdtemp()) / "no_extension"
>>> _ = p.write_bytes(b"\\x89MCAP0\\r\\n" + bytes(64))
>>> sniff(p)
<InputFormat.MCAP: 'MCAP file'>
>>> _ = p.write_bytes(bytes([2, 0, 1, 0, 0xB2, 0x07, 0, 0]) + bytes(64))
>>> input_format(p)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
sss_canonical_ros.io.formats.UnreadableInputError: ... is a Lowrance SL2 log: not read by ...
"""

from __future__ import annotations

import enum
import os
import struct
from pathlib import Path

from sss_canonical_ros.errors import SssCanonicalError
from sss_canonical_ros.files import check_regular_input

__all__ = [
    "READ_FORMATS",
    "SNIFF_BYTES",
    "InputFormat",
    "UnreadableInputError",
    "accepted_inputs",
    "input_format",
    "recognise",
    "sniff",
]

#: Bytes read from the start of a file to tell its format.
SNIFF_BYTES = 64
#: A Humminbird DAT file holds one recording's metadata: never more than this.
_DAT_MAX_BYTES = 65536


class InputFormat(enum.Enum):
    """The inputs :func:`sniff` tells apart; :attr:`read` says whether this version reads it."""

    ROSBAG2 = "rosbag2 folder"
    MCAP = "MCAP file"
    SQLITE3 = "rosbag2 sqlite3 file"
    XTF = "XTF file"
    LOWRANCE_SLG = "Lowrance SLG log"
    LOWRANCE_SL2 = "Lowrance SL2 log"
    LOWRANCE_SL3 = "Lowrance SL3 log"
    HUMMINBIRD_DAT = "Humminbird DAT file"
    HUMMINBIRD_SON = "Humminbird SON file"
    HUMMINBIRD_IDX = "Humminbird IDX file"
    EDGETECH_JSF = "EdgeTech JSF file"
    KLEIN_SDF = "Klein SDF file"
    GARMIN_RSD = "Garmin RSD file"

    @property
    def read(self) -> bool:
        """True for the formats this version reads."""
        return self in READ_FORMATS

    @property
    def named(self) -> str:
        """With its article, as a sentence says it: ``an MCAP file``, ``a Lowrance SL2 log``."""
        return ("an " if self.value[0] in "AEIMX" else "a ") + self.value

    @property
    def is_bag(self) -> bool:
        """True for the rosbag2 inputs (a folder, or one storage file of either kind)."""
        return self in (InputFormat.ROSBAG2, InputFormat.MCAP, InputFormat.SQLITE3)


#: The formats read by this version.
READ_FORMATS = (InputFormat.ROSBAG2, InputFormat.MCAP, InputFormat.SQLITE3, InputFormat.XTF)

#: Where the content says nothing, the extension (lower case) decides.
_EXTENSIONS = {".mcap": InputFormat.MCAP, ".db3": InputFormat.SQLITE3, ".xtf": InputFormat.XTF}

_MCAP_MAGIC = b"\x89MCAP0\r\n"
_SQLITE_MAGIC = b"SQLite format 3\x00"
_XTF_FILE_FORMAT = 0x7B
_SON_MAGIC = b"\xc0\xde\xab\x21"
_JSF_MARKER = b"\x01\x16"  # 0x1601, little-endian
_SDF_MARKER = b"\xff\xff\xff\xff"
_RSD_MAGIC = struct.pack("<I", 0xD9264B7C)
_LOWRANCE = {1: InputFormat.LOWRANCE_SLG, 2: InputFormat.LOWRANCE_SL2,
             3: InputFormat.LOWRANCE_SL3}


def accepted_inputs() -> str:
    """The inputs this version reads, as the error lines list them."""
    return ("a rosbag2 folder (sqlite3 or MCAP storage), an MCAP file or an XTF file, "
            "told by their content")


def _by_content(head: bytes, size: int, suffix: str) -> InputFormat | None:
    """The format of a file whose first bytes are ``head`` (``size`` bytes long), or None."""
    if head.startswith(_MCAP_MAGIC):
        return InputFormat.MCAP
    if head.startswith(_SQLITE_MAGIC):
        return InputFormat.SQLITE3
    if head.startswith(_SON_MAGIC):
        return InputFormat.HUMMINBIRD_SON
    if _RSD_MAGIC in head[:16]:
        return InputFormat.GARMIN_RSD
    if len(head) >= 12 and head.startswith(_SDF_MARKER) and (
            3000 <= struct.unpack_from("<I", head, 8)[0] < 6000):
        return InputFormat.KLEIN_SDF
    if len(head) >= 16 and head.startswith(_JSF_MARKER) and head[2] > 0:
        return InputFormat.EDGETECH_JSF  # marker, then a non-zero protocol version
    if len(head) >= 8:
        kind, version, block = struct.unpack_from("<HHH", head, 0)
        if kind in _LOWRANCE and version <= 2 and 128 <= block:
            return _LOWRANCE[kind]
    if head[:1] in (b"\xc1", b"\xc3") and size <= _DAT_MAX_BYTES and len(head) >= 4 and (
            head[3] <= 1):
        return InputFormat.HUMMINBIRD_DAT
    if head[:1] == bytes([_XTF_FILE_FORMAT]):
        return InputFormat.XTF  # its second byte, SystemType, is not fixed by the format
    if suffix == ".idx" and size and size % 8 == 0 and head[4:8] == b"\x00\x00\x00\x00":
        return InputFormat.HUMMINBIRD_IDX
    return None


def sniff(path: str | Path) -> InputFormat | None:
    """The format of ``path`` from its content (None: not one :class:`InputFormat` names).

    A folder is a rosbag2 folder when it holds ``metadata.yaml``. A file is never opened
    unless it is a regular file (a FIFO would block).
    """
    p = Path(path)
    if p.is_dir():
        # Any metadata.yaml makes it a bag: the bag reader refuses one that is no regular file.
        return InputFormat.ROSBAG2 if (p / "metadata.yaml").exists() else None
    check_regular_input(p, "input")
    try:
        with open(p, "rb") as f:
            head = f.read(SNIFF_BYTES)
            size = os.fstat(f.fileno()).st_size
    except OSError as e:
        raise SssCanonicalError(f"{p}: cannot be read ({e.strerror or e})") from e
    return _by_content(head, size, p.suffix.lower())


def recognise(path: str | Path) -> InputFormat | None:
    """:func:`sniff`'s format, else (a file whose content says nothing) its extension's."""
    p = Path(path)
    found = sniff(p)
    if found is None and p.is_file():
        found = _EXTENSIONS.get(p.suffix.lower())
    return found


class UnreadableInputError(SssCanonicalError):
    """An input this version does not read; the message says what it is and what is read."""


def input_format(path: str | Path) -> InputFormat:
    """The format :func:`sniff` finds, else the extension's; refuses the rest in one line.

    Raises :class:`UnreadableInputError` for a missing path, a format not read (named), a
    folder without ``metadata.yaml`` (pointing to ``batch`` when bags are under it) and a
    file neither its content nor its extension places.
    """
    p = Path(path)
    if not p.exists():
        raise UnreadableInputError(f"{p} does not exist")
    found = recognise(p)
    if found is not None and found.read:
        return found
    read = f"(formats read: {accepted_inputs()})"
    if found is not None:
        raise UnreadableInputError(f"{p} is {found.named}: not read by this version {read}")
    if p.is_dir():
        raise UnreadableInputError(_folder_message(p, read))
    raise UnreadableInputError(f"{p} is not an input this version reads: its content matches "
                               f"no known format {read}")


def _folder_message(folder: Path, read: str) -> str:
    """Why a folder is not a bag, and what to do when it holds surveys."""
    text = f"{folder} is a folder without metadata.yaml, so not a rosbag2 bag {read}"
    held = _surveys_under(folder)
    if held:
        text += (f"; it holds {held} survey{'s' if held > 1 else ''}: give "
                 f"{'one' if held > 1 else 'it'} as the input, or run `sss-canonical batch "
                 f"{folder} -o OUTDIR` for all")
    return text


def _surveys_under(folder: Path, limit: int = 1000) -> int:
    """Surveys (bag folders, readable files) found under ``folder``, up to ``limit``."""
    count = 0
    for root, dirs, files in os.walk(folder, followlinks=False):
        if "metadata.yaml" in files and Path(root) != folder:
            count += 1
            dirs[:] = []
            continue
        for name in files:
            f = Path(root) / name
            try:
                kind = sniff(f) if f.is_file() and not f.is_symlink() else None
            except SssCanonicalError:
                kind = None
            if kind is not None and kind.read:
                count += 1
        if count >= limit:
            break
    return count
