"""Files at the edges of the package, for every layer: inputs read safely, outputs written
whole, and only the package's own outputs ever replaced (docs/spec.md section 4).

- **Inputs.** :func:`check_regular_input` refuses a FIFO, a device or a socket without opening
  it (opening a FIFO blocks until someone writes; ``/dev/zero`` never ends), and
  :func:`read_bounded` reads at most a given number of bytes of a small file (a parameter
  file, a ``metadata.yaml``), so a symlink to ``/dev/zero`` or a huge file gives one line.
- **Outputs.** :func:`check_output` is the one check before an output is written: an existing
  file is refused unless ``--overwrite``, and even then replaced only when it is a file of its
  :class:`FileFormat` this package wrote (a PNG carrying the package's ``Software`` chunk, an
  NPZ holding the arrays the package writes, a JSON document with its keys, a CSV with its
  columns, ...); anything else is refused with the reason. :func:`write_whole` (a stream) and
  :func:`whole_file` (a path, for writers that want one: GDAL) write under a temporary name
  beside the output and rename it into place, so an output file is either whole or absent,
  never 0 bytes or half written; both make that check first.
  :func:`check_writable_folder` tries a temporary file in the folder an output goes to before
  anything is written (a read-only folder is refused up front, leaving nothing behind).

>>> out = Path("numbers.json")
>>> NUMBERS = FileFormat(FileKind.JSON, ("numbers",), "numbers JSON")
>>> _ = write_whole(out, lambda f: f.write('{"numbers": [1, 2]}'), NUMBERS, text=True)
>>> write_whole(out, lambda f: f.write("{}"), NUMBERS, text=True)
Traceback (most recent call last):
...
sss_canonical_ros.errors.SssCanonicalError: ... exists; refusing to overwrite it (use --overwrite)
>>> _ = write_whole(out, lambda f: f.write('{"numbers": []}'), NUMBERS, overwrite=True, text=True)
>>> out.read_text()
'{"numbers": []}'
"""

from __future__ import annotations

import enum
import io
import json
import os
import stat
import tempfile
import zipfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sss_canonical_ros.errors import SssCanonicalError, os_error_line

__all__ = [
    "GEOTIFF",
    "PNG",
    "PNG_SOFTWARE",
    "FileFormat",
    "FileKind",
    "check_output",
    "check_regular_input",
    "check_writable_folder",
    "read_bounded",
    "whole_file",
    "write_whole",
]

#: The ``Software`` text chunk of every PNG the package writes (how --overwrite knows its own).
PNG_SOFTWARE = "sss_canonical_ros"
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_NPY_MAGIC = b"\x93NUMPY"
#: Read no more of a file than this to tell whether the package wrote it.
_HEAD_BYTES = 1 << 16
#: A JSON output larger than this is not read to tell (it is refused).
_MAX_JSON_BYTES = 16 * 1024 * 1024


class FileKind(str, enum.Enum):
    """The kinds of file the package writes, each known as its own by what it holds."""

    PNG = "png"  # the Software text chunk PNG_SOFTWARE
    NPZ = "npz"  # the arrays of its FileFormat's marks
    NPY = "npy"  # a NumPy array file
    GEOTIFF = "geotiff"  # a TIFF tag SOFTWARE starting with PNG_SOFTWARE
    JSON = "json"  # an object holding the keys of its marks
    CSV = "csv"  # a header row holding the columns of its marks
    TEXT = "text"  # a first line starting with its one mark
    FOLDER = "folder"  # a folder of outputs (a bag): its format's ``replaceable`` says


@dataclass(frozen=True)
class FileFormat:
    """One kind of output, as ``--overwrite`` recognises a file of it this package wrote.

    ``marks``: the arrays (NPZ), keys (JSON), header columns (CSV) or first-line prefix (TEXT)
    every such file of the package holds; ``name`` says what it is in a refusal; ``also``:
    other layouts of the same output (a file of any of them is the package's);
    ``replaceable``: for a FOLDER, raises with the reason unless the existing folder is one
    the package may replace (io/bags.py ``check_overwritable`` for a bag).
    """

    kind: FileKind
    marks: tuple[str, ...] = ()
    name: str = ""
    also: tuple[FileFormat, ...] = ()
    replaceable: Callable[[Path], None] | None = None

    def __str__(self) -> str:
        return self.name or self.kind.value.upper()

    def wrote(self, path: Path) -> bool:
        """True when ``path`` is a regular file of this format that the package wrote."""
        if path.is_symlink() or not path.is_file():
            return False
        try:
            if _RECOGNISE[self.kind](path, self.marks):
                return True
        except (OSError, ValueError, zipfile.BadZipFile):
            pass
        return any(other.wrote(path) for other in self.also)


def _png(path: Path, _: tuple[str, ...]) -> bool:
    with open(path, "rb") as f:
        head = f.read(_HEAD_BYTES)
    return head.startswith(_PNG_SIGNATURE) and (
        b"tEXtSoftware\x00" + PNG_SOFTWARE.encode()) in head


def _npz(path: Path, marks: tuple[str, ...]) -> bool:
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
    return all(f"{m}.npy" in names for m in marks)


def _npy(path: Path, _: tuple[str, ...]) -> bool:
    with open(path, "rb") as f:
        return f.read(len(_NPY_MAGIC)) == _NPY_MAGIC


def _geotiff(path: Path, _: tuple[str, ...]) -> bool:
    import rasterio  # only mosaics are GeoTIFFs: rasterio is there when they are written
    from rasterio.errors import RasterioError

    try:
        with rasterio.open(path) as src:
            return str(src.tags().get("SOFTWARE", "")).startswith(PNG_SOFTWARE)
    except RasterioError:
        return False


def _json(path: Path, marks: tuple[str, ...]) -> bool:
    if path.stat().st_size > _MAX_JSON_BYTES:
        return False
    doc = json.loads(path.read_bytes())
    return isinstance(doc, dict) and all(m in doc for m in marks)


def _first_line(path: Path) -> str:
    with open(path, "rb") as f:
        return f.read(_HEAD_BYTES).split(b"\n", 1)[0].decode("utf-8").rstrip("\r")


def _csv(path: Path, marks: tuple[str, ...]) -> bool:
    columns = {c.strip() for c in _first_line(path).split(",")}
    return all(m in columns for m in marks)


def _text(path: Path, marks: tuple[str, ...]) -> bool:
    return _first_line(path).startswith(marks[0])


_RECOGNISE: dict[FileKind, Callable[[Path, tuple[str, ...]], bool]] = {
    FileKind.PNG: _png, FileKind.NPZ: _npz, FileKind.NPY: _npy, FileKind.GEOTIFF: _geotiff,
    FileKind.JSON: _json, FileKind.CSV: _csv, FileKind.TEXT: _text,
}

#: Every PNG the package writes (mono8 pictures, figures, previews).
PNG = FileFormat(FileKind.PNG, name="PNG")
#: Every GeoTIFF mosaic the package writes (tag SOFTWARE ``sss_canonical_ros ...``).
GEOTIFF = FileFormat(FileKind.GEOTIFF, name="GeoTIFF")


def check_regular_input(path: Path, what: str = "input") -> os.stat_result:
    """The ``stat`` of ``path`` (symlinks followed), or SssCanonicalError when it is missing or
    not a regular file (FIFO, device, socket); never opens it."""
    try:
        st = os.stat(path)
    except OSError as e:
        raise SssCanonicalError(f"cannot read {what} {path}: {e.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        kind = ("a FIFO" if stat.S_ISFIFO(st.st_mode) else
                "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
        raise SssCanonicalError(f"{what} {path} is {kind}; only regular files are read")
    return st


def read_bounded(path: Path, limit: int, what: str = "file") -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes (SssCanonicalError otherwise)."""
    st = check_regular_input(path, what)
    if st.st_size > limit:
        raise SssCanonicalError(f"{what} {path} is {st.st_size} bytes, more than the "
                                f"{limit} such a file may have")
    try:
        with open(path, "rb") as f:
            data = f.read(limit + 1)
    except OSError as e:
        raise SssCanonicalError(f"cannot read {what} {path}: {e.strerror}") from None
    if len(data) > limit:  # it grew while we looked
        raise SssCanonicalError(f"{what} {path} is more than {limit} bytes")
    return data


def check_writable_folder(folder: Path, what: str,
                          error: type[SssCanonicalError] = SssCanonicalError) -> None:
    """``error`` unless a file can be created in ``folder`` (tried, then removed)."""
    if not folder.is_dir():
        raise error(f"folder {folder} for {what} does not exist")
    try:
        with tempfile.TemporaryFile(dir=folder, prefix=".sss-probe-"):
            pass
    except OSError as e:
        raise error(f"cannot write {what} in {folder}: {e.strerror}") from None


def check_output(path: str | Path, overwrite: bool, fmt: FileFormat,
                 error: type[SssCanonicalError] = SssCanonicalError) -> None:
    """The one check before an output is written: ``error`` (one line, the reason) when
    ``path`` exists and ``overwrite`` is not given, or when it exists and is not a file of
    ``fmt`` this package wrote (a folder, a symbolic link, the user's file)."""
    path = Path(path)
    if not (path.exists() or path.is_symlink()):
        return
    if not overwrite:
        raise error(f"{path} exists; refusing to overwrite it (use --overwrite)")
    if fmt.kind is FileKind.FOLDER:
        assert fmt.replaceable is not None, "a FOLDER format says what it may replace"
        fmt.replaceable(path)  # raises its own error, with the reason
        return
    refuse = f"refusing to replace {path} for --overwrite"
    if path.is_symlink() or not path.is_file():
        raise error(f"{path} is not a regular file; {refuse}")
    if not fmt.wrote(path):
        raise error(f"{path} is not a {fmt} this package wrote; {refuse}")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def whole_file(path: str | Path, fmt: FileFormat, overwrite: bool = False, *,
               durable: bool = False, checked: bool = False,
               error: type[SssCanonicalError] = SssCanonicalError) -> Iterator[Path]:
    """A temporary path beside ``path`` to write the output to; renamed to ``path`` when the
    block ends without an error, removed when it raises.

    :func:`check_output` first, unless ``checked`` (the caller rewrites a file it made
    itself). Without ``overwrite`` an existing ``path`` is refused also when it appeared
    meanwhile (the rename never clobbers). ``durable``: synced to disk before the rename (a
    file others read while it is rewritten: the batch manifest). OSError (a full disk)
    becomes a one-line ``error``.
    """
    path = Path(path)
    if not checked:
        check_output(path, overwrite, fmt, error)
    try:
        fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".partial")
    except OSError as e:
        raise error(f"cannot write {path}: {os_error_line(e)}") from None
    tmp = Path(name)
    try:
        # mkstemp makes the file private (0600); the output gets the mode open() would give.
        os.fchmod(fd, 0o666 & ~_umask())
        os.close(fd)
        yield tmp
        if durable:
            with open(tmp, "rb") as f:
                os.fsync(f.fileno())
        if overwrite:
            os.replace(tmp, path)
        else:
            _link_or_move(tmp, path)
    except FileExistsError:
        _remove_quietly(tmp)
        raise error(f"{path} exists; refusing to overwrite it (use --overwrite)") from None
    except OSError as e:
        _remove_quietly(tmp)
        raise error(f"cannot write {path}: {os_error_line(e)}") from None
    except BaseException:
        _remove_quietly(tmp)
        raise


def write_whole(path: str | Path, write: Callable[[Any], object], fmt: FileFormat,
                overwrite: bool = False, *, text: bool = False, durable: bool = False,
                checked: bool = False,
                error: type[SssCanonicalError] = SssCanonicalError) -> Path:
    """``write(f)`` into a temporary file beside ``path``, then rename it to ``path``
    (:func:`whole_file`); ``f`` is binary, or UTF-8 text with ``text`` (``newline=""``, as
    the csv module wants). Returns ``path``.
    """
    path = Path(path)
    with whole_file(path, fmt, overwrite, durable=durable, checked=checked, error=error) as tmp:
        with open(tmp, "wb") as raw:
            if text:
                with io.TextIOWrapper(raw, encoding="utf-8", newline="") as f:
                    write(f)
            else:
                write(raw)
    return path


def _link_or_move(tmp: Path, path: Path) -> None:
    """``tmp`` to ``path`` unless ``path`` exists (FileExistsError)."""
    try:
        os.link(tmp, path)  # atomic and fails if path exists: never clobbers
    except FileExistsError:
        raise
    except OSError:  # a file system without hard links
        if path.exists():
            raise FileExistsError(path) from None
        os.replace(tmp, path)
        return
    os.unlink(tmp)


def _remove_quietly(path: Path) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass
