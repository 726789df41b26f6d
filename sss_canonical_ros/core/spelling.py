"""Close names for a misspelt one: the "did you mean" of a refused or ignored parameter.

A parameter name nobody declared (``lamberian_law``) is a typo far more often than a wish: the
node warns of it and the replayer refuses it (docs/spec.md section 3), each naming the declared
parameter the typo is closest to (``difflib``'s ratio, as Python's own "did you mean" does).

>>> did_you_mean("lamberian_law", ["lambertian_law", "beam_correction"])
" (did you mean 'lambertian_law'?)"
>>> did_you_mean("colour", ["lambertian_law"])
''
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = ["closest_name", "did_you_mean"]

#: difflib's similarity a name needs to be suggested (its default, 0.6, as Python uses).
CUTOFF = 0.6


def closest_name(name: str, known: Iterable[str]) -> str | None:
    """The name of ``known`` closest to ``name`` when close enough, else None."""
    matches = difflib.get_close_matches(name, sorted(set(known)), n=1, cutoff=CUTOFF)
    return matches[0] if matches else None


def did_you_mean(name: str, known: Iterable[str]) -> str:
    """``" (did you mean 'x'?)"`` for the closest name of ``known``, or ``""``."""
    match = closest_name(name, known)
    return f" (did you mean {match!r}?)" if match is not None else ""
