"""``batch --mosaic``: the mosaic of a batch's inputs, built on the cluster (docs/batch.md).

Each input's canonical rows and poses are read back from its ``canonical.npz`` (the rows are
mapped from the stored zip member, not loaded) and placed into a mosaic accumulator of its own
by one task per input (``mosaic.accumulate``: the same placement, blend and weights as
``sss-canonical mosaic``); each task leaves its tiles' partial sums in a part folder. One last
task merges the parts tile by tile (sums add, nearest-to-track minima compare: the order does
not matter) and writes the GeoTIFF window by window. Memory per task stays within
``max_memory`` MB of tiles (the rest spooled to disk), whatever the inputs' sizes.
"""

from __future__ import annotations

import json
import math
import shutil
import struct
import tempfile
import time
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sss_canonical_ros.batch.inputs import NPZ
from sss_canonical_ros.batch.manifest import Entry, Status
from sss_canonical_ros.mosaic.accumulate import Blend, MosaicAccumulator
from sss_canonical_ros.mosaic.crs import Reprojection, choose_crs
from sss_canonical_ros.mosaic.grid import MosaicError, RasterGrid
from sss_canonical_ros.mosaic.options import MosaicOptions
from sss_canonical_ros.mosaic.writer import write_accumulated

__all__ = ["BatchMosaic", "batch_mosaic", "merge_parts", "mosaic_part", "npz_member",
           "read_crs"]

#: Pings placed per call of the accumulator.
CHUNK = 1024
_PART = "part.json"


@dataclass
class BatchMosaic:
    """What ``batch --mosaic`` made (the manifest's ``mosaic``): its status (``ok`` or
    ``failed``) and one-line reason, the GeoTIFF, its pixel size (m), CRS and size, the inputs
    placed and those left out (name -> why)."""

    output: str
    resolution: float
    status: Status = Status.FAILED
    reason: str = ""
    crs: str = ""
    inputs: list[str] = field(default_factory=list)
    left_out: dict[str, str] = field(default_factory=dict)
    width: int = 0
    height: int = 0
    bounds: list[float] = field(default_factory=list)
    pixels_with_data: int = 0
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    def to_json(self) -> dict[str, object]:
        d = asdict(self)
        d["status"] = self.status.value
        return d

    def lines(self) -> list[str]:
        """As the batch's summary prints it."""
        if not self.ok:
            return [f"failed  mosaic {self.output}: {self.reason}"]
        return [f"mosaic  {self.output}: {self.width} x {self.height} px at "
                f"{self.resolution:g} m, CRS {self.crs or '(none)'}, from {len(self.inputs)} "
                "inputs", *(f"note    mosaic without {k}: {v}" for k, v in self.left_out.items())]


def npz_member(path: Path, name: str) -> np.ndarray:
    """Array ``name`` of an uncompressed ``.npz``, memory-mapped from inside the zip file."""
    with zipfile.ZipFile(path) as z:
        info = z.getinfo(f"{name}.npy")
    if info.compress_type != zipfile.ZIP_STORED:
        with np.load(path) as z:
            return np.asarray(z[name])
    with open(path, "rb") as f:
        f.seek(info.header_offset)
        local = f.read(30)
        name_len, extra_len = struct.unpack("<HH", local[26:30])
        f.seek(info.header_offset + 30 + name_len + extra_len)
        version = np.lib.format.read_magic(f)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
        else:
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
        offset = f.tell()
    if math.prod(shape) == 0:
        return np.zeros(shape, dtype)
    return np.memmap(path, dtype=dtype, mode="r", offset=offset, shape=shape,
                     order="F" if fortran else "C")


def read_crs(npz: Path) -> tuple[str, float]:
    """The CRS (or frame) of an output's poses, and its swath's largest ``|offset|`` (m)."""
    with np.load(npz) as z:
        offsets = z["display_offsets"]
        return str(z["crs"]), float(np.max(np.abs(offsets))) if offsets.size else 0.0


def mosaic_part(npz: str, part: str, options: MosaicOptions, target_crs: str,
                weight_scale: float) -> dict[str, object]:
    """Place one output's rows into ``part`` (a new folder); returns what it placed."""
    path, folder = Path(npz), Path(part)
    folder.mkdir(parents=True)
    with np.load(path) as z:
        offsets = np.asarray(z["display_offsets"], np.float64)
        position = np.asarray(z["position"], np.float64).reshape(-1, 2)
        heading = np.asarray(z["heading_deg"], np.float64)
        crs = str(z["crs"])
    rows = npz_member(path, "canonical")
    with_pose = int(np.count_nonzero(np.isfinite(position).all(axis=1)))
    info: dict[str, object] = {"npz": npz, "pings": int(rows.shape[0]), "with_pose": with_pose,
                               "crs": crs, "tiles": 0, "bounds": None}
    if with_pose and rows.shape[0]:
        project = Reprojection(crs, target_crs)
        with MosaicAccumulator(options.resolution, offsets, blend=Blend(options.blend),
                               weight_scale=weight_scale, max_gap=options.max_gap,
                               max_memory_mb=options.max_memory, spool_dir=folder) as acc:
            for lo in range(0, rows.shape[0], CHUNK):
                hi = min(lo + CHUNK, rows.shape[0])
                x, y, h = project(position[lo:hi, 0], position[lo:hi, 1], heading[lo:hi])
                acc.add(np.asarray(rows[lo:hi]), x, y, h)
            info["bounds"] = acc.pixel_bounds()
            keys = acc.tile_keys()
            t = acc.lattice.tile
            np.save(folder / "keys.npy", np.array(keys, np.int64).reshape(-1, 2))
            a = np.lib.format.open_memmap(folder / "a.npy", "w+", np.float32, (len(keys), t, t))
            b = np.lib.format.open_memmap(folder / "b.npy", "w+", np.float32, (len(keys), t, t))
            for i, key in enumerate(keys):
                planes = acc.take_tile(key)
                assert planes is not None  # listed by tile_keys
                a[i], b[i] = planes
            a.flush()
            b.flush()
            del a, b
            info["tiles"] = len(keys)
    (folder / _PART).write_text(json.dumps(info))  # last: the part is complete
    return info


def merge_parts(parts: list[str], options: MosaicOptions, target_crs: str,
                inputs: list[str]) -> tuple[RasterGrid, int]:
    """Merge the parts tile by tile into the GeoTIFF ``options.output``; returns its grid and
    the number of pixels with data."""
    out = Path(options.output)
    spool = Path(parts[0]).parent if parts else out.resolve().parent
    with MosaicAccumulator(options.resolution, np.array([-1.0, 1.0]), blend=Blend(options.blend),
                           max_memory_mb=options.max_memory, spool_dir=spool) as acc:
        for part in map(Path, parts):
            info = json.loads((part / _PART).read_text())
            if not info["tiles"]:
                continue
            bounds = tuple(info["bounds"])
            keys = np.load(part / "keys.npy")
            a = np.load(part / "a.npy", mmap_mode="r")
            b = np.load(part / "b.npy", mmap_mode="r")
            for i, (ti, tj) in enumerate(keys):
                acc.merge_tile((int(ti), int(tj)), a[i], b[i], bounds)
            del a, b
        return write_accumulated(out, acc, target_crs, overwrite=options.overwrite, tags={
            "SOFTWARE": "sss_canonical_ros batch --mosaic", "BLEND": options.blend,
            "INPUTS": ", ".join(inputs)})


#: ``wait(futures)``: until every future is done (a stop signal raises KeyboardInterrupt).
Wait = Callable[[list[Any]], None]


def _replayed(entries: Sequence[Entry], out: Path, result: BatchMosaic
              ) -> list[tuple[str, Path, str, float]]:
    """``(name, npz, CRS, swath reach)`` of the inputs done (``ok`` or ``skipped``); the
    others are left out, with why."""
    done = []
    for e in entries:
        if e.status not in (Status.OK, Status.SKIPPED):
            result.left_out[e.name] = f"its replay failed ({e.reason})"
            continue
        npz = out / e.name / NPZ
        try:
            crs, reach = read_crs(npz)
        except (OSError, KeyError, ValueError) as err:
            result.left_out[e.name] = f"cannot read {npz}: {err}"
            continue
        done.append((e.name, npz, crs, reach))
    return done


def _one_line(err: BaseException, kind: bool = False) -> str:
    text = f"{type(err).__name__}: {err}" if kind else str(err)
    return " ".join(text.split())


def _place_and_merge(client: Any, done: list[tuple[str, Path, str, float]], parts_dir: Path,
                     options: MosaicOptions, result: BatchMosaic, wait: Wait) -> None:
    """A part per input on the cluster, then one task merging them into the GeoTIFF."""
    # The default weight scale as one accumulator over all inputs would take it: the first's.
    scale = options.weight_scale or max(done[0][3] / 4.0, 1e-6)
    futures = [client.submit(mosaic_part, str(npz), str(parts_dir / name), options, result.crs,
                             scale, pure=False) for name, npz, _, _ in done]
    wait(futures)
    parts, names = [], []
    for (name, _, _, _), fut in zip(done, futures, strict=True):
        try:
            info = fut.result()
        except Exception as err:  # noqa: BLE001 - that input is left out, with the reason
            result.left_out[name] = _one_line(err, kind=True)
            continue
        if not info["tiles"]:
            result.left_out[name] = "no ping has a pose"
            continue
        parts.append(str(parts_dir / name))
        names.append(name)
    result.inputs = names
    if not parts:
        result.reason = "no canonical bin has a pose and a value: nothing to mosaic"
        return
    merge = client.submit(merge_parts, parts, options, result.crs, names, pure=False)
    wait([merge])
    try:
        grid, result.pixels_with_data = merge.result()
    except Exception as err:  # noqa: BLE001 - the mosaic fails alone, with the reason
        result.reason = _one_line(err)
        return
    result.width, result.height, result.bounds = grid.width, grid.height, list(grid.bounds)
    result.status = Status.OK


def batch_mosaic(client: Any, entries: Sequence[Entry], out: Path, options: MosaicOptions,
                 wait: Wait) -> BatchMosaic:
    """The mosaic of every input of ``entries`` done, on ``client``'s cluster (module
    docstring): never raises for a bad input or a failed task, the result says why."""
    start = time.perf_counter()
    result = BatchMosaic(str(Path(options.output).resolve()), options.resolution)
    done = _replayed(entries, out, result)
    try:
        result.crs = choose_crs([(name, crs) for name, _, crs, _ in done], options.crs)
    except MosaicError as e:
        result.reason = str(e)
        return result
    if not done:
        result.reason = "no input was replayed: nothing to mosaic"
        return result
    parts_dir = Path(tempfile.mkdtemp(prefix=".mosaic-parts-", dir=out))
    try:
        _place_and_merge(client, done, parts_dir, options, result, wait)
    finally:
        shutil.rmtree(parts_dir, ignore_errors=True)  # the batch's own temporary folder
        result.seconds = round(time.perf_counter() - start, 3)
    return result
