"""The inputs of a batch: folders expanded into surveys, an output name each, the hash that
says whether an earlier output is still the output of this input with these parameters, and
the task a worker runs for one input (docs/spec.md section 6)."""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from sss_canonical_ros import __version__
from sss_canonical_ros.errors import SssCanonicalError
from sss_canonical_ros.io.formats import InputFormat, input_format, recognise
from sss_canonical_ros.io.survey import SurveySource

__all__ = ["BAG", "NPZ", "BatchInput", "InputTask", "find_inputs", "input_hash", "is_survey"]

BAG = "canonical"
"""``OUTDIR/<name>/canonical/``: the canonical rosbag2 folder, as ``replay -o`` writes it."""
NPZ = "canonical.npz"
"""``OUTDIR/<name>/canonical.npz``, as ``replay --npz`` writes it."""

#: Survey files found under a folder (a rosbag2 folder is any folder holding metadata.yaml).
SURVEY_SUFFIXES = (".mcap", ".xtf")
#: What a folder search takes as a survey, told by the content (io.formats).
_FOUND = (InputFormat.ROSBAG2, InputFormat.MCAP, InputFormat.XTF)


@dataclass(frozen=True)
class BatchInput:
    """One survey of a batch: where it is, its output folder's name, or why it cannot run."""

    path: Path
    """As given or as found under a given folder (absolute)."""
    name: str
    """``OUTDIR/<name>/`` receives its outputs; unique in the batch."""
    missing: str = ""
    """Non-empty: the input cannot be run, and this is why (one line)."""


@dataclass(frozen=True)
class InputTask:
    """What a worker needs to run one input (pickled to the worker, and on to its replay
    process): the survey and how to read it, where its outputs go, and their hash."""

    survey: SurveySource
    """One input, with the batch's parameters, topics and XTF pair."""
    outdir: str
    name: str
    hash: str
    overwrite: bool = False
    progress_topic: str = ""
    """Dask event topic for the pings read so far (empty: none)."""

    @property
    def source(self) -> str:
        """The input's path, as the manifest names it."""
        return str(self.survey.path)


def is_survey(path: Path) -> bool:
    """A rosbag2 folder, or an MCAP or XTF file told by its content, or by its extension
    where the content says nothing (io.formats: a damaged survey is found, and fails)."""
    try:
        return recognise(path) in _FOUND
    except SssCanonicalError:  # not a regular file, or unreadable: not a survey to run
        return False


def _walk(folder: Path, skip: Path | None) -> list[Path]:
    """Every survey under ``folder``, sorted; a bag's own files (its .mcap) are not surveys."""
    found: list[Path] = []
    for root, dirs, files in os.walk(folder, followlinks=False):
        here = Path(root)
        if skip is not None and here.resolve() == skip:
            dirs[:] = []
            continue
        if "metadata.yaml" in files:
            found.append(here)
            dirs[:] = []  # the bag's storage files belong to it
            continue
        dirs.sort()
        found.extend(here / f for f in sorted(files) if is_survey(here / f))
    return sorted(found)


def _refusal(path: Path) -> str:
    """Why a given input cannot run ("" when it can), in one line (io.formats)."""
    try:
        input_format(path)
    except SssCanonicalError as e:
        return str(e)
    return ""


def _stem(path: Path) -> str:
    return path.stem if path.suffix.lower() in SURVEY_SUFFIXES else path.name


def find_inputs(given: Iterable[str | Path], outdir: str | Path) -> list[BatchInput]:
    """The surveys named by ``given`` (files, bags, or folders searched for both), in order.

    A path that does not exist, or a folder with no survey under it, is kept as an input that
    fails with its reason, so the manifest lists everything the user asked for. ``outdir`` is
    never searched (a batch's outputs are bags too). Names are the survey's file stem or folder
    name; surveys sharing one get the first 8 hex digits of their path's hash appended.
    """
    out = Path(outdir).resolve()
    paths: list[tuple[Path, str]] = []
    for g in given:
        p = Path(g).absolute()
        if not p.exists():
            paths.append((p, f"{g} does not exist"))
        elif p.is_dir() and not is_survey(p):
            found = _walk(p, out)
            if not found:
                paths.append((p, f"{g} holds no rosbag2 folder, MCAP or XTF file"))
            paths.extend((f, "") for f in found)
        else:
            paths.append((p, _refusal(p)))
    seen: set[Path] = set()
    unique: list[tuple[Path, str]] = []
    for p, why in paths:
        key = p.resolve()
        if key not in seen:
            seen.add(key)
            unique.append((p, why))
    stems = [_stem(p) for p, _ in unique]
    inputs = []
    for (p, why), stem in zip(unique, stems, strict=True):
        name = stem or "input"
        if stems.count(stem) > 1:
            name = f"{stem}-{hashlib.sha256(str(p.resolve()).encode()).hexdigest()[:8]}"
        inputs.append(BatchInput(p, name, why))
    return inputs


def _fingerprint(path: Path) -> list[list[object]]:
    """``[relative path, size, mtime_ns]`` of every file of the survey (a stat, not a read:
    an archive of terabytes is re-checked in seconds; a rewritten file changes its mtime)."""
    files = sorted(f for f in path.rglob("*") if f.is_file()) if path.is_dir() else [path]
    out: list[list[object]] = []
    for f in files:
        st = f.stat()
        out.append([f.relative_to(path).as_posix() if path.is_dir() else f.name,
                    st.st_size, st.st_mtime_ns])
    return out


def input_hash(path: Path, params: Mapping[str, object], options: Mapping[str, object]) -> str:
    """sha256 of the input's files (names, sizes, modification times), the parameters as
    given, the replay options and the package version: equal hashes, equal outputs."""
    try:
        files = _fingerprint(path)
        with open(path / "metadata.yaml" if path.is_dir() else path, "rb") as f:
            f.read(1)  # unreadable input: fail here, with the reason, not on a worker
    except OSError as e:
        raise SssCanonicalError(f"cannot read {path}: {e.strerror or e}") from e
    doc = {"files": files, "params": dict(params), "options": dict(options),
           "version": __version__}
    text = json.dumps(doc, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()
