"""``OUTDIR/manifest.json``: every input of a batch with what became of it, rewritten
atomically (a temporary file renamed over it, sss_canonical_ros.files) as inputs finish
(docs/spec.md section 6). A ``manifest.json`` in OUTDIR that is not a batch's is refused."""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from enum import Enum
from pathlib import Path

from sss_canonical_ros.files import FileFormat, FileKind, write_whole

__all__ = ["MANIFEST", "MANIFEST_JSON", "Entry", "Manifest", "Status", "write_json"]

MANIFEST = "manifest.json"
#: The manifest, as a rerun knows one a batch wrote (what it may replace).
MANIFEST_JSON = FileFormat(FileKind.JSON, ("counts", "inputs"), "batch manifest")


class Status(str, Enum):
    """What became of one input. ``pending`` only while the batch runs."""

    OK = "ok"
    FAILED = "failed"
    SKIPPED = "skipped"
    PENDING = "pending"


@dataclass
class Entry:
    """One input's line of the manifest (and of its output folder's completion marker)."""

    input: str
    name: str
    status: Status = Status.PENDING
    reason: str = ""
    pings_read: int = 0
    pings_written: int = 0
    seconds: float = 0.0
    worker: str = ""
    hash: str = ""
    output: str = ""

    def to_json(self) -> dict[str, object]:
        d = asdict(self)
        d["status"] = self.status.value
        return d

    @classmethod
    def from_json(cls, d: dict) -> Entry:
        known = {k: d[k] for k in cls.__dataclass_fields__ if k in d}
        known["status"] = Status(known.get("status", Status.FAILED.value))
        return cls(**known)


def write_json(path: Path, doc: object, fmt: FileFormat, overwrite: bool = False,
               checked: bool = False) -> None:
    """``doc`` as ``path`` (indented), synced and renamed into place: a reader sees the old
    file or the new, never half (``checked``: the caller has checked ``path`` is its own)."""
    text = json.dumps(doc, indent=1) + "\n"
    write_whole(path, lambda f: f.write(text), fmt, overwrite, text=True, durable=True,
                checked=checked)


@dataclass
class Manifest:
    """The manifest of one run of a batch."""

    path: Path
    entries: list[Entry]
    info: dict[str, object] = field(default_factory=dict)
    min_interval: float = 0.5
    """Seconds between rewrites while inputs finish (a batch of thousands stays cheap)."""
    _last: float = 0.0
    _written: bool = False  # once written, the file is this manifest's own: not re-checked

    def counts(self) -> dict[str, int]:
        out = {s.value: 0 for s in Status}
        for e in self.entries:
            out[e.status.value] += 1
        return out

    def write(self, force: bool = True) -> None:
        """Rewrite the file; with ``force`` False, only if the last rewrite is old enough."""
        now = time.monotonic()
        if not force and now - self._last < self.min_interval:
            return
        self._last = now
        doc = {**self.info, "counts": self.counts(),
               "inputs": [e.to_json() for e in self.entries]}
        write_json(self.path, doc, MANIFEST_JSON, overwrite=True, checked=self._written)
        self._written = True
