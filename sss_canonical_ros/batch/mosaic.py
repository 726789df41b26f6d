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
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sss_canonical_ros.mosaic.accumulate import DEFAULT_MAX_GAP, Blend, MosaicAccumulator
from sss_canonical_ros.mosaic.grid import MosaicError

__all__ = ["MosaicOptions", "merge_parts", "mosaic_part", "npz_member", "read_crs"]

#: Pings placed per call of the accumulator.
CHUNK = 1024
_PART = "part.json"


@dataclass(frozen=True)
class MosaicOptions:
    """What ``batch --mosaic`` was asked for (the options of ``sss-canonical mosaic``)."""

    output: str
    resolution: float
    crs: str | None = None
    blend: Blend = Blend.WEIGHTED
    weight_scale: float | None = None
    max_gap: float = DEFAULT_MAX_GAP
    max_memory: float = 256.0
    overwrite: bool = False

    def __post_init__(self) -> None:
        # A name from the command line becomes the enum (a bad one fails as Blend's ValueError).
        object.__setattr__(self, "blend", Blend(self.blend))

    def check(self) -> None:
        """A bad option: MosaicError with the reason, before anything runs."""
        from sss_canonical_ros.mosaic.writer import parse_crs

        if not (math.isfinite(self.resolution) and self.resolution > 0):
            raise MosaicError(f"--resolution must be a positive number of metres, got "
                              f"{self.resolution}")
        if self.crs and parse_crs(self.crs) is None:
            raise MosaicError(f"--crs {self.crs!r} is not a CRS pyproj knows")
        out = Path(self.output)
        if out.exists() and not self.overwrite:
            raise MosaicError(f"{out} exists; refusing to overwrite it (use --overwrite)")
        if not out.resolve().parent.is_dir():
            raise MosaicError(f"cannot write {out}: folder {out.resolve().parent} does not "
                              "exist")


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
    from sss_canonical_ros.commands.mosaic import Reprojection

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
                inputs: list[str]) -> dict[str, object]:
    """Merge the parts tile by tile into the GeoTIFF ``options.output``; returns its size."""
    from sss_canonical_ros.mosaic.writer import write_accumulated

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
        grid, filled = write_accumulated(out, acc, target_crs, overwrite=options.overwrite, tags={
            "SOFTWARE": "sss_canonical_ros batch --mosaic", "BLEND": options.blend,
            "INPUTS": ", ".join(inputs)})
    return {"width": grid.width, "height": grid.height, "bounds": list(grid.bounds),
            "pixels_with_data": filled}


def remove_parts(folder: Path) -> None:
    """The part folders of one mosaic (the batch's own temporary folder)."""
    shutil.rmtree(folder, ignore_errors=True)
