"""Scores of a folder of patch pairs, the comparison with a baseline, JSON and the paper's tables.

Every pair is first brought to one orientation (``evaluation.orientation``: patch 2 turned by
180 degrees when the lines ran opposite ways), then scored under an
:class:`EvaluationOptions` protocol (``evaluation.protocol``: the authors' by default).

JSON of one folder (``sss-canonical evaluate DIR --json FILE``)::

    {"pairs": [{"name", "turned", "correlation", "chi_square", "kl_divergence",
                "sift": {"total", "correct", "accuracy"}, "orb": {...}}],
     "summary": {"n_pairs", "protocol", "histogram", "correlation_patches",
                 "representation", "n_turned",
                 "correlation_mean", "chi_square_mean", "kl_divergence_mean",
                 "sift_accuracy", "orb_accuracy"},
     "comparison": {...}}          # only with a baseline

NaN (an all-zero patch, no match at all) is written as null; without OpenCV ``sift`` and
``orb`` are null. Summary accuracies pool the pairs: all correct matches over all matches.
``comparison`` (pairs matched by file name, a :class:`Comparison`) holds ``baseline`` (its
folder), ``n_pairs`` and, per metric, ``proportion_improved`` (pairs better than their baseline
pair: higher correlation or accuracy, lower distance) and ``average_improvement``, the paper's
rho on the means over the matched pairs: ``(R' - R) / R`` for correlation and accuracy,
``(d - d') / d`` for distances (an :class:`Improvement`; ``sift``/``orb`` null without them).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sss_canonical_ros.errors import EvaluationError
from sss_canonical_ros.evaluation.descriptors import (
    DESCRIPTORS,
    KEYPOINT_SIZE,
    MatchResult,
    match_keypoints,
    opencv_available,
)
from sss_canonical_ros.evaluation.metrics import (
    chi_square,
    chi_square_alt,
    common_width_correlation,
    correlation,
    intensity_histograms,
    kl_div_opencv,
    kl_divergence,
    opencv_histogram,
)
from sss_canonical_ros.evaluation.orientation import orient_pair
from sss_canonical_ros.evaluation.pairs import REPRESENTATIONS, PatchPair, load_pairs
from sss_canonical_ros.evaluation.protocol import (
    CLIP_CANONICAL,
    CLIP_RAW,
    PAPER_HISTOGRAM_BINS,
    PAPER_KEYPOINT_SIZE,
    CorrelationPatches,
    HistogramPixels,
    Protocol,
    to_8bit,
)
from sss_canonical_ros.files import FileFormat, FileKind

__all__ = [
    "Comparison",
    "EVALUATION_JSON",
    "Evaluation",
    "EvaluationOptions",
    "Improvement",
    "PairScores",
    "compare",
    "evaluate_folder",
    "evaluate_pairs",
    "format_tables",
    "score_pair",
]

#: ``evaluate --json``: one folder's ``Evaluation.to_dict``, or ``{"methods": ...}`` of them.
EVALUATION_JSON = FileFormat(FileKind.JSON, ("pairs", "summary"), "JSON of evaluate",
                             also=(FileFormat(FileKind.JSON, ("methods",)),))

#: Higher is better for these; lower for the distances.
_HIGHER = {"correlation": True, "chi_square": False, "kl_divergence": False}


@dataclass(frozen=True)
class EvaluationOptions:
    """How pairs are scored (``evaluation.protocol``): the authors' protocol, with whole-patch
    histograms (``histogram=HistogramPixels.FIRST_ROW`` is their code's, for the paper's
    numbers). ``correlation`` None is the protocol's own: as stored (paper), turned (legacy).
    """

    protocol: Protocol = Protocol.PAPER
    histogram: HistogramPixels = HistogramPixels.PATCH
    clip_canonical: float = CLIP_CANONICAL
    clip_raw: float = CLIP_RAW
    correlation: CorrelationPatches | None = None

    def __post_init__(self) -> None:
        for name in ("clip_canonical", "clip_raw"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise EvaluationError(f"{name} must be a positive factor, got {value}")

    def clip(self, representation: str) -> float:
        return self.clip_raw if representation == "raw" else self.clip_canonical

    @property
    def correlation_patches(self) -> CorrelationPatches:
        """The images the correlation compares under this protocol."""
        if self.correlation is not None:
            return self.correlation
        return (CorrelationPatches.TURNED if self.protocol is Protocol.LEGACY
                else CorrelationPatches.AS_STORED)

    def describe(self) -> str:
        """One line saying what the tables measured."""
        turned = self.correlation_patches is CorrelationPatches.TURNED
        corr = "correlation of patch 2 turned" if turned else "correlation as stored"
        if self.protocol is Protocol.LEGACY:
            return ("protocol: legacy (2..98th percentile 8 bits, keypoints 31 px, ratio 0.8, "
                    f"64-bin normalised histograms, {corr})")
        rows = ("each patch's first row (counts)" if self.histogram is HistogramPixels.FIRST_ROW
                else "every pixel of each patch, normalised to sum 1")
        return (f"protocol: paper (clip {self.clip_canonical:g} x mean canonical, "
                f"{self.clip_raw:g} x mean raw, min-max 8 bits, keypoints 16 px, ratio 0.8, "
                f"256-bin OpenCV histograms of {rows}, {corr})")


@dataclass(frozen=True)
class PairScores:
    """Every metric of one pair; ``sift``/``orb`` None when OpenCV is absent."""

    name: str
    correlation: float
    chi_square: float
    kl_divergence: float
    sift: MatchResult | None = None
    orb: MatchResult | None = None
    turned: bool = False

    def to_dict(self) -> dict:
        out = {
            "name": self.name,
            "turned": self.turned,
            "correlation": _finite(self.correlation),
            "chi_square": _finite(self.chi_square),
            "kl_divergence": _finite(self.kl_divergence),
        }
        for d in DESCRIPTORS:
            m = getattr(self, d)
            out[d] = None if m is None else {
                "total": m.total, "correct": m.correct, "accuracy": _finite(m.accuracy)
            }
        return out


def _finite(x: float) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


def score_pair(
    name: str,
    pair: PatchPair,
    descriptors: bool = True,
    options: EvaluationOptions | None = None,
    representation: str = "canonical",
) -> PairScores:
    """Correlation, both histogram distances and (when asked) SIFT and ORB of one pair.

    ``representation`` (``raw`` or ``canonical``) picks the clip factor of the paper protocol;
    a pair that says its own (its ``representation`` key) overrides it.
    """
    opts = options or EvaluationOptions()
    stored = pair
    pair, turned = orient_pair(pair)
    kind = pair.representation or representation
    if kind not in REPRESENTATIONS:
        raise EvaluationError(f"representation must be one of {', '.join(REPRESENTATIONS)}, "
                              f"got {kind!r}")
    if opts.protocol is Protocol.PAPER:
        img1, img2 = (to_8bit(p, opts.clip(kind)) for p in (pair.image1, pair.image2))
        if opts.histogram is HistogramPixels.FIRST_ROW:
            h1, h2 = (opencv_histogram(p[0], PAPER_HISTOGRAM_BINS) for p in (img1, img2))
        else:  # every pixel, as a distribution: patches of other sizes compare alike
            h1, h2 = (_distribution(opencv_histogram(p, PAPER_HISTOGRAM_BINS))
                      for p in (img1, img2))
        chi, kl = chi_square_alt(h1, h2), kl_div_opencv(h1, h2)
        size, edge = PAPER_KEYPOINT_SIZE, 0
    else:
        img1, img2 = pair.image1, pair.image2
        h1, h2 = intensity_histograms(pair.image1, pair.image2)
        chi, kl = chi_square(h1, h2), kl_divergence(h1, h2)
        size, edge = KEYPOINT_SIZE, None
    matches = {}
    if descriptors:
        for d in DESCRIPTORS:
            matches[d] = match_keypoints(
                img1, img2, pair.keypoints1, pair.keypoints2, d, keypoint_size=size,
                orb_edge_threshold=edge,
            )
    if opts.correlation_patches is CorrelationPatches.AS_STORED:
        corr = common_width_correlation(stored.image1, stored.image2)  # the authors' own
    else:
        corr = correlation(pair.image1, pair.image2)
    return PairScores(
        name,
        corr,
        chi,
        kl,
        turned=turned,
        **matches,
    )


def _distribution(counts: np.ndarray) -> np.ndarray:
    """Counts -> fractions summing to 1 (all zero stays all zero)."""
    total = float(counts.sum())
    return counts / total if total > 0 else counts


@dataclass(frozen=True)
class Evaluation:
    """The scores of every pair of one folder (one method)."""

    source: str
    pairs: tuple[PairScores, ...]
    descriptors: bool
    options: EvaluationOptions = EvaluationOptions()
    representation: str = "canonical"

    def by_name(self) -> dict[str, PairScores]:
        return {p.name: p for p in self.pairs}

    def mean(self, metric: str) -> float:
        values = np.array([getattr(p, metric) for p in self.pairs], dtype=np.float64)
        values = values[np.isfinite(values)]
        return float(values.mean()) if values.size else math.nan

    def matches(self, descriptor: str) -> tuple[int, int]:
        """``(total, correct)`` over every pair."""
        results = [getattr(p, descriptor) for p in self.pairs]
        return sum(r.total for r in results if r), sum(r.correct for r in results if r)

    def accuracy(self, descriptor: str) -> float:
        if not self.descriptors:
            return math.nan
        total, correct = self.matches(descriptor)
        return correct / total if total else math.nan

    def summary(self) -> dict:
        return {
            "n_pairs": len(self.pairs),
            "protocol": self.options.protocol.value,
            "histogram": self.options.histogram.value,
            "correlation_patches": self.options.correlation_patches.value,
            "representation": self.representation,
            "n_turned": sum(p.turned for p in self.pairs),
            "correlation_mean": _finite(self.mean("correlation")),
            "chi_square_mean": _finite(self.mean("chi_square")),
            "kl_divergence_mean": _finite(self.mean("kl_divergence")),
            "sift_accuracy": _finite(self.accuracy("sift")),
            "orb_accuracy": _finite(self.accuracy("orb")),
        }

    def to_dict(self, baseline: Evaluation | None = None) -> dict[str, Any]:
        out: dict[str, Any] = {"pairs": [p.to_dict() for p in self.pairs],
                               "summary": self.summary()}
        if baseline is not None:
            out["comparison"] = compare(self, baseline).to_dict()
        return out


def evaluate_pairs(
    source: str,
    pairs: dict[str, PatchPair],
    descriptors: bool | None = None,
    options: EvaluationOptions | None = None,
    representation: str = "canonical",
    progress: Callable[[int], None] | None = None,
) -> Evaluation:
    """Score ``{name: pair}``; descriptors default to whether OpenCV is there.

    ``progress(1)`` is called after each pair.
    """
    use = opencv_available() if descriptors is None else descriptors
    if use and not opencv_available():
        raise EvaluationError("SIFT/ORB need OpenCV: pip install 'sss_canonical_ros[eval]'")
    opts = options or EvaluationOptions()
    scores = []
    for n, p in pairs.items():
        scores.append(score_pair(n, p, use, opts, representation))
        if progress is not None:
            progress(1)
    return Evaluation(source, tuple(scores), use, opts, representation)


def evaluate_folder(
    folder: str | Path,
    descriptors: bool | None = None,
    options: EvaluationOptions | None = None,
    representation: str = "canonical",
    progress: Callable[[int], None] | None = None,
) -> Evaluation:
    """Score every ``*.npz`` pair of ``folder`` (``representation``: see :func:`score_pair`;
    ``progress(1)`` after each pair)."""
    return evaluate_pairs(str(folder), load_pairs(folder), descriptors, options,
                          representation, progress)


def _accuracy_of(result: MatchResult | None) -> float:
    return result.correct / result.total if result and result.total else 0.0


@dataclass(frozen=True)
class Improvement:
    """One metric of a method against its baseline (module docstring); None where undefined
    (no finite pair, a zero baseline)."""

    proportion_improved: float | None
    """Fraction of the matched pairs that did better than their baseline pair."""
    average_improvement: float | None
    """The paper's rho on the means over the matched pairs."""


@dataclass(frozen=True)
class Comparison:
    """A method's scores against a baseline's, pairs matched by name (module docstring)."""

    baseline: str
    """The baseline's folder."""
    n_pairs: int
    correlation: Improvement
    chi_square: Improvement
    kl_divergence: Improvement
    sift: Improvement | None
    """None unless both were scored with the descriptors; likewise ``orb``."""
    orb: Improvement | None

    def metric(self, name: str) -> Improvement | None:
        """The :class:`Improvement` of ``name`` (a metric or a descriptor)."""
        value: Improvement | None = getattr(self, name)
        return value

    def to_dict(self) -> dict[str, Any]:
        """The ``comparison`` object of the JSON (module docstring), in this field order."""
        return asdict(self)


def _improvement(new: np.ndarray, old: np.ndarray, higher: bool) -> Improvement:
    ok = np.isfinite(new) & np.isfinite(old)
    better = new[ok] > old[ok] if higher else new[ok] < old[ok]
    m_new, m_old = (float(a[ok].mean()) if ok.any() else math.nan for a in (new, old))
    rho = (m_new - m_old) / m_old if higher else (m_old - m_new) / m_old
    return Improvement(_finite(float(better.mean()) if ok.any() else math.nan),
                       _finite(rho if m_old else math.nan))


def _descriptor_improvement(mine: Sequence[MatchResult | None],
                            base: Sequence[MatchResult | None]) -> Improvement:
    new = np.array([_accuracy_of(r) for r in mine])
    old = np.array([_accuracy_of(r) for r in base])
    acc_new, acc_old = _pooled(mine), _pooled(base)
    return Improvement(float(np.mean(new > old)),
                       _finite((acc_new - acc_old) / acc_old if acc_old else math.nan))


def compare(evaluation: Evaluation, baseline: Evaluation) -> Comparison:
    """The comparison of ``evaluation`` with ``baseline`` (module docstring), pairs matched by
    name."""
    base = baseline.by_name()
    names = [p.name for p in evaluation.pairs if p.name in base]
    if not names:
        raise EvaluationError(
            f"no pair of {evaluation.source} has a namesake in the baseline {baseline.source}"
        )
    mine = evaluation.by_name()
    metrics = {
        metric: _improvement(np.array([getattr(mine[n], metric) for n in names], np.float64),
                             np.array([getattr(base[n], metric) for n in names], np.float64),
                             higher)
        for metric, higher in _HIGHER.items()
    }
    both = evaluation.descriptors and baseline.descriptors
    descriptors = {
        d: _descriptor_improvement([getattr(mine[n], d) for n in names],
                                   [getattr(base[n], d) for n in names]) if both else None
        for d in DESCRIPTORS
    }
    return Comparison(baseline.source, len(names), metrics["correlation"],
                      metrics["chi_square"], metrics["kl_divergence"], descriptors["sift"],
                      descriptors["orb"])


def _pooled(results: Sequence[MatchResult | None]) -> float:
    total = sum(r.total for r in results if r)
    return sum(r.correct for r in results if r) / total if total else math.nan


# -- tables ------------------------------------------------------------------------------


def _pct(x: float | None) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{100 * x:.2f}%"


def _num(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x:.4f}"


def _table(title: str, header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    line = "  ".join("-" * w for w in widths)
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    body = [fmt.format(*r).rstrip() for r in rows]
    return "\n".join([title, line, fmt.format(*header).rstrip(), line, *body, line])


def _best(values: list[float], higher: bool) -> set[int]:
    """Indices of the best value (all of them on a tie)."""
    arr = np.array(values, dtype=np.float64)
    if not np.isfinite(arr).any():
        return set()
    best = np.nanmax(arr) if higher else np.nanmin(arr)
    return {i for i, v in enumerate(arr) if v == best}


_Rows = list[tuple[str, Evaluation]]


def _mark(text: str, i: int, best: set[int]) -> str:
    return text + " *" if i in best else text


def _improved(comparison: Comparison | None, metric: str) -> tuple[str, str]:
    """``(proportion improved, average improvement)`` cells of one method, "-" without one."""
    m = comparison.metric(metric) if comparison is not None else None
    if m is None:
        return "-", "-"
    return _pct(m.proportion_improved), _pct(m.average_improvement)


def _correlation_table(rows_all: _Rows, comps: dict[str, Comparison | None]) -> str:
    means = [ev.mean("correlation") for _, ev in rows_all]
    best = _best(means, True)
    rows = []
    for i, (name, _ev) in enumerate(rows_all):
        improved, average = _improved(comps[name], "correlation")
        rows.append([name, improved, _mark(_num(means[i]), i, best), average])
    return _table("TABLE I: correlation (higher is better)",
                  ["Method", "Improved patches", "Average similarity", "Average improvement"],
                  rows)


def _distance_table(rows_all: _Rows, comps: dict[str, Comparison | None]) -> str:
    rows = []
    for metric, label in (("chi_square", "Chi-square"), ("kl_divergence", "KL-divergence")):
        means = [ev.mean(metric) for _, ev in rows_all]
        best = _best(means, False)
        for i, (name, _ev) in enumerate(rows_all):
            improved, average = _improved(comps[name], metric)
            rows.append([label if i == 0 else "", name, improved,
                         _mark(_num(means[i]), i, best), average])
    return _table("TABLE II: histogram distance (lower is better)",
                  ["Distance metric", "Method", "Improved patches", "Average score",
                   "Average decrease"], rows)


def _descriptor_table(rows_all: _Rows) -> str:
    if not all(ev.descriptors for _, ev in rows_all):
        return ("TABLE III: skipped, SIFT and ORB were not computed (OpenCV is not "
                "installed: pip install 'sss_canonical_ros[eval]', or --no-descriptors)")
    rows = []
    for d in DESCRIPTORS:
        accs = [ev.accuracy(d) for _, ev in rows_all]
        best = _best(accs, True)
        for i, (name, ev) in enumerate(rows_all):
            total, correct = ev.matches(d)
            rows.append([d.upper() if i == 0 else "", name, str(total), str(correct),
                         _mark(_pct(accs[i]), i, best)])
    return _table("TABLE III: descriptor matching at the annotated keypoints",
                  ["Descriptors", "Method", "Total matches", "Correct matches", "Accuracy"],
                  rows)


def format_tables(
    methods: Sequence[tuple[str, Evaluation]], baseline: tuple[str, Evaluation] | None = None
) -> str:
    """Tables I-III of the paper for ``methods`` (name, scores); the best value marked ``*``.

    The baseline comes first (the paper's "None" row, raw images); every other method gets
    its proportion of improved pairs and its rho against it.
    """
    rows_all = ([baseline] if baseline else []) + [m for m in methods if m is not baseline]
    comps = {
        name: (compare(ev, baseline[1]) if baseline and ev is not baseline[1] else None)
        for name, ev in rows_all
    }
    out = [_correlation_table(rows_all, comps), _distance_table(rows_all, comps),
           _descriptor_table(rows_all)]
    first = rows_all[0][1] if rows_all else None
    if first is not None:
        turned = ", ".join(f"{name} {sum(p.turned for p in ev.pairs)}/{len(ev.pairs)}"
                           for name, ev in rows_all)
        out.insert(0, f"{first.options.describe()}\npairs with patch 2 turned by 180 deg: "
                      f"{turned}")
    return "\n\n".join(out)
