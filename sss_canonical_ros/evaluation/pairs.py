"""Patch pairs: two equally sized windows of two sidescan images around one keypoint set.

File format (one ``.npz`` per pair, ``numpy.savez``; speckled floats barely compress):

- ``image1``, ``image2``: 2-D float arrays of equal shape ``(rows, cols)``, rows are pings and
  columns are samples (raw) or bins (canonical) of ONE side, in display order; NaN = no data.
- ``keypoints1``, ``keypoints2``: ``(K, 2)`` float arrays of ``(row, column)`` inside the patch
  (pixel centres at integers, OpenCV's convention), matched by index: ``keypoints1[k]`` and
  ``keypoints2[k]`` are the same point of the seafloor.
- Optional (``sss-canonical pairs`` writes them, docs/spec.md section 6): ``transform1``,
  ``transform2``, ``(2, 3)`` affine maps of patch pixel ``(column, row)`` to world ``(x, y)``
  (east, north, in the survey's CRS); ``line1``, ``line2``, the names of the two survey lines;
  ``representation``, ``raw`` or ``canonical`` (how ``evaluate`` clips the patch before 8 bits).

Extraction follows the paper: each image is split into port and starboard first (a window never
crosses the nadir, where pixel distances do not follow the seafloor), and both windows get the
same size: the larger of the two keypoint bounding boxes plus ``margin`` on every side, centred
on each image's own keypoints.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sss_canonical_ros.core.config import LAMBERTIAN_LAWS
from sss_canonical_ros.errors import EvaluationError
from sss_canonical_ros.files import FileFormat, FileKind, write_whole

__all__ = [
    "PAIR_NPZ",
    "REPRESENTATIONS",
    "PairWindows",
    "PatchPair",
    "check_extras",
    "check_pair",
    "extract_pair",
    "load_pair",
    "load_pairs",
    "method_folders",
    "pair_windows",
    "save_pair",
]

_KEYS = ("image1", "image2", "keypoints1", "keypoints2")
_TRANSFORMS = ("transform1", "transform2")
_TEXTS = ("line1", "line2", "representation")
REPRESENTATIONS = ("raw", "canonical")
#: A pair file, as ``--overwrite`` knows one this package wrote (the arrays every pair has).
PAIR_NPZ = FileFormat(FileKind.NPZ, _KEYS, "patch pair NPZ")
#: Method folders in the order they are reported: raw first, then the laws.
_ORDER = ("raw", *LAMBERTIAN_LAWS)


@dataclass(frozen=True)
class PatchPair:
    """Two patches and their matched keypoints (see the module docstring)."""

    image1: np.ndarray
    image2: np.ndarray
    keypoints1: np.ndarray
    keypoints2: np.ndarray
    transform1: np.ndarray | None = None
    transform2: np.ndarray | None = None
    line1: str | None = None
    line2: str | None = None
    representation: str | None = None

    def __post_init__(self) -> None:
        check_pair(self.image1, self.image2, self.keypoints1, self.keypoints2, "patch pair")
        check_extras(self.transform1, self.transform2, self.representation, "patch pair")


def check_extras(transform1, transform2, representation, where: str) -> None:
    """Raise EvaluationError when the optional keys of a pair are malformed."""
    if (transform1 is None) != (transform2 is None):
        raise EvaluationError(f"{where}: transform1 and transform2 come together or not at all")
    for name, t in (("transform1", transform1), ("transform2", transform2)):
        if t is not None and (np.shape(t) != (2, 3) or not np.all(np.isfinite(t))):
            raise EvaluationError(f"{where}: {name} must be a finite (2, 3) affine, got "
                                  f"shape {np.shape(t)}")
        if t is not None and abs(np.linalg.det(np.asarray(t, dtype=np.float64)[:, :2])) == 0:
            raise EvaluationError(f"{where}: {name} is singular")
    if representation is not None and representation not in REPRESENTATIONS:
        raise EvaluationError(f"{where}: representation must be one of "
                              f"{', '.join(REPRESENTATIONS)}, got {representation!r}")


def check_pair(image1, image2, keypoints1, keypoints2, where: str) -> None:
    """Raise EvaluationError saying how the four arrays of a pair are malformed."""
    for name, image in (("image1", image1), ("image2", image2)):
        if image.ndim != 2 or image.dtype.kind not in "uif" or 0 in image.shape:
            raise EvaluationError(
                f"{where}: {name} must be a non-empty 2-D real array, got {image.dtype} "
                f"{image.shape}"
            )
    if image1.shape != image2.shape:
        raise EvaluationError(
            f"{where}: image1 {image1.shape} and image2 {image2.shape} must have one shape"
        )
    for name, kp in (("keypoints1", keypoints1), ("keypoints2", keypoints2)):
        if kp.ndim != 2 or kp.shape[1] != 2 or kp.dtype.kind not in "uif":
            raise EvaluationError(f"{where}: {name} must be (K, 2) (row, column), got {kp.shape}")
    if keypoints1.shape != keypoints2.shape:
        raise EvaluationError(
            f"{where}: keypoints1 {keypoints1.shape} and keypoints2 {keypoints2.shape} must be "
            f"matched by index (same K)"
        )


def save_pair(path: str | Path, pair: PatchPair, overwrite: bool = False) -> Path:
    """Write ``pair`` as ``path`` (``.npz``), whole; refuse an existing file unless
    ``overwrite`` (and then replace only a pair file, sss_canonical_ros.files)."""
    path = Path(path)
    arrays = {k: getattr(pair, k) for k in _KEYS}
    for k in (*_TRANSFORMS, *_TEXTS):
        value = getattr(pair, k)
        if value is not None:
            arrays[k] = np.asarray(value, dtype=np.float64 if k in _TRANSFORMS else None)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_whole(path, lambda f: np.savez(f, **arrays), PAIR_NPZ, overwrite,
                       error=EvaluationError)


def method_folders(folder: Path) -> list[tuple[str, Path]]:
    """``(name, folder)`` of each method sub-folder holding pairs, raw first then the laws."""
    subs = [p for p in folder.iterdir() if p.is_dir() and any(p.glob("*.npz"))]
    rank = {name: i for i, name in enumerate(_ORDER)}
    subs.sort(key=lambda p: (rank.get(p.name, len(rank)), p.name))
    return [(p.name, p) for p in subs]


def load_pair(path: str | Path) -> PatchPair:
    """Read one pair file, checking the format."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in _KEYS if k not in data.files]
            if missing:
                raise EvaluationError(
                    f"{path}: not a patch pair, missing {', '.join(missing)} (has "
                    f"{', '.join(data.files) or 'nothing'})"
                )
            image1, image2, kp1, kp2 = (np.asarray(data[k]) for k in _KEYS)
            t1, t2 = (np.asarray(data[k], dtype=np.float64) if k in data.files else None
                      for k in _TRANSFORMS)
            line1, line2, kind = (str(data[k]) if k in data.files else None for k in _TEXTS)
    except (OSError, ValueError) as e:
        raise EvaluationError(f"{path}: cannot read as .npz: {e}") from e
    check_pair(image1, image2, kp1, kp2, where=str(path))
    check_extras(t1, t2, kind, str(path))
    return PatchPair(image1, image2, kp1, kp2, t1, t2, line1, line2, kind)


def load_pairs(folder: str | Path) -> dict[str, PatchPair]:
    """Every ``*.npz`` pair of ``folder``, by file stem, in name order."""
    folder = Path(folder)
    if not folder.is_dir():
        raise EvaluationError(f"{folder} is not a folder of patch pairs")
    files = sorted(folder.glob("*.npz"))
    if not files:
        raise EvaluationError(f"{folder} holds no .npz patch pairs")
    return {f.stem: load_pair(f) for f in files}


def _window(center: float, size: int, lo: int, hi: int, what: str) -> int:
    """Start of a ``size`` window centred on ``center`` and moved to fit in ``[lo, hi)``."""
    if size > hi - lo:
        raise EvaluationError(f"a {size}-pixel window does not fit the {hi - lo} {what}")
    start = int(round(center - (size - 1) / 2.0))
    return min(max(start, lo), hi - size)


@dataclass(frozen=True)
class PairWindows:
    """Where a pair's two patches lie in their images: one ``shape``, two top-left corners."""

    shape: tuple[int, int]
    origin1: tuple[int, int]
    origin2: tuple[int, int]


def pair_windows(
    keypoints1: np.ndarray,
    keypoints2: np.ndarray,
    pings1: int,
    pings2: int,
    sides1: tuple[int, int],
    sides2: tuple[int, int],
    margin: int = 40,
) -> PairWindows:
    """The windows :func:`extract_pair` cuts (arguments as there; ``pings`` = image rows)."""
    kp1 = np.asarray(keypoints1, dtype=np.float64)
    kp2 = np.asarray(keypoints2, dtype=np.float64)
    for kp, (lo, hi), name in ((kp1, sides1, "keypoints1"), (kp2, sides2, "keypoints2")):
        if kp.ndim != 2 or kp.shape[-1] != 2 or kp.shape[0] == 0:
            raise EvaluationError(f"{name} must be a non-empty (K, 2) array, got {kp.shape}")
        if kp[:, 1].min() < lo - 0.5 or kp[:, 1].max() > hi - 0.5:
            raise EvaluationError(f"{name} leave their side's columns [{lo}, {hi})")
    span = np.maximum(np.ptp(kp1, axis=0), np.ptp(kp2, axis=0))
    rows, cols = (int(np.ceil(s)) + 1 + 2 * margin for s in span)
    origins = []
    for kp, pings, (lo, hi) in ((kp1, pings1, sides1), (kp2, pings2, sides2)):
        centre = (kp.min(axis=0) + kp.max(axis=0)) / 2.0
        origins.append((_window(centre[0], rows, 0, pings, "pings of the image"),
                        _window(centre[1], cols, lo, hi, "columns of the side")))
    return PairWindows((rows, cols), origins[0], origins[1])


def extract_pair(
    image1: np.ndarray,
    image2: np.ndarray,
    keypoints1: np.ndarray,
    keypoints2: np.ndarray,
    sides1: tuple[int, int],
    sides2: tuple[int, int],
    margin: int = 40,
) -> PatchPair:
    """Cut a pair out of two images around matched keypoints, one side of each image.

    Args:
        image1, image2: ``(pings, width)`` images (any width each).
        keypoints1, keypoints2: ``(K, 2)`` ``(row, column)`` in the whole images.
        sides1, sides2: the ``[first, end)`` columns of the side holding each keypoint set
            (``(0, n)`` port or ``(n, 2n)`` starboard of a ``2n`` display row).
        margin: pixels around the larger keypoint bounding box.
    """
    kp1 = np.asarray(keypoints1, dtype=np.float64)
    kp2 = np.asarray(keypoints2, dtype=np.float64)
    for name, image in (("image1", image1), ("image2", image2)):
        if np.ndim(image) != 2:
            raise EvaluationError(f"{name} must be a 2-D image, got shape {np.shape(image)}")
    win = pair_windows(kp1, kp2, image1.shape[0], image2.shape[0], sides1, sides2, margin)
    rows, cols = win.shape
    patches = []
    for image, kp, (r0, c0) in ((image1, kp1, win.origin1), (image2, kp2, win.origin2)):
        patch = np.asarray(image[r0 : r0 + rows, c0 : c0 + cols], dtype=np.float32)
        patches.append((patch, kp - np.array([r0, c0], dtype=np.float64)))
    return PatchPair(patches[0][0], patches[1][0], patches[0][1], patches[1][1])
