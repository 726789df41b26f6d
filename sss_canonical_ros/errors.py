"""Exceptions of sss_canonical_ros, each saying what was wrong with the input."""

from __future__ import annotations

from typing import Any

__all__ = [
    "BagError",
    "BathymetryError",
    "ConfigError",
    "EvaluationError",
    "GridError",
    "PingFormatError",
    "SimulationError",
    "SssCanonicalError",
    "XtfError",
    "os_error_line",
]


class SssCanonicalError(Exception):
    """Base of every error this package raises on purpose."""


class ConfigError(SssCanonicalError, ValueError):
    """A transform or node parameter is out of its allowed range."""


class GridError(ConfigError):
    """A canonical grid would exceed ``MAX_BINS_PER_SIDE`` (core/config.py): the parameters, or
    the first ping that would fix the grid, are refused."""


class PingFormatError(SssCanonicalError, ValueError):
    """A ping message cannot be read as a sidescan ping (encoding, size, layout)."""


class BagError(SssCanonicalError):
    """A bag cannot be read or written: missing, truncated, corrupt, or an unknown topic."""


class BathymetryError(SssCanonicalError):
    """A bathymetry grid (DEM) cannot be used: not a readable GeoTIFF, no georeferencing, an
    unknown unit, or a CRS the poses cannot be placed in (io/bathymetry.py)."""


class XtfError(SssCanonicalError):
    """An XTF file cannot be read: not XTF, truncated or corrupt, or no sidescan channels.

    ``summary`` is what an import wrote before the fault, where one was under way
    (io.xtf_import ``XtfImportSummary``).
    """

    summary: Any = None


class SimulationError(SssCanonicalError, ValueError):
    """A survey simulation option is out of range, or its output folder is not usable."""


class EvaluationError(SssCanonicalError, ValueError):
    """Patch pairs cannot be read or compared: a bad file, shapes, or no pairs to compare."""


def os_error_line(e: OSError) -> str:
    """An OSError in one line: ``FILE: No space left on device`` (no errno number, no chain).

    >>> os_error_line(OSError(28, "No space left on device", "out/x.mcap"))
    'out/x.mcap: No space left on device'
    """
    what = e.strerror or " ".join(str(e).split()) or type(e).__name__
    return f"{e.filename}: {what}" if e.filename else what
