"""``sss-canonical evaluate DIR [--baseline RAW_DIR] [--json FILE]``: the paper's metrics.

DIR is either a folder of patch pairs (``*.npz``), or a folder of such folders, one per method
(as ``simulate`` writes under ``pairs/``): then every method is scored, ``raw`` (or
``--baseline``) is the baseline, and ``--json`` holds ``{"methods": {name: <one-folder JSON>}}``.

The protocol is the authors' by default (``evaluation.protocol``): the baseline and a folder
named ``raw`` are clipped at ``--clip-raw`` (3) times the patch mean, the others at
``--clip-canonical`` (2.1), unless a pair file says its own ``representation``.
Histograms take every pixel of each 8-bit patch, normalised to sum 1; ``--histogram
first-row`` counts the first row only, as the authors' ``calcHist`` call did (it reproduces
the paper's Table II scale). The correlation compares the two images as stored (the
authors' ``correlation(patch)``); ``--correlation turned`` compares them after patch 2 is
turned to patch 1's orientation.
``--protocol legacy`` scores as this package did before (percentile 8 bits, 31 px keypoints,
64-bin normalised histograms, correlation of the turned patches).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from sss_canonical_ros.commands.progress import progress_bar
from sss_canonical_ros.errors import EvaluationError
from sss_canonical_ros.evaluation.descriptors import opencv_available
from sss_canonical_ros.evaluation.pairs import method_folders
from sss_canonical_ros.evaluation.protocol import (
    CLIP_CANONICAL,
    CLIP_RAW,
    CorrelationPatches,
    HistogramPixels,
    Protocol,
)
from sss_canonical_ros.evaluation.report import (
    EVALUATION_JSON,
    Evaluation,
    EvaluationOptions,
    evaluate_folder,
    format_tables,
)
from sss_canonical_ros.files import check_output, write_whole

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``evaluate``."""
    parser.add_argument("folder", metavar="DIR",
                        help="folder of patch pairs, or of one such folder per method")
    parser.add_argument("--baseline", metavar="RAW_DIR",
                        help="pairs to compare with, matched by file name (default: DIR/raw)")
    parser.add_argument("--json", metavar="FILE", help="write the scores as JSON (new file)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an existing --json file this package wrote")
    parser.add_argument("--no-descriptors", action="store_true", help="skip SIFT and ORB")
    parser.add_argument("--protocol", choices=[p.value for p in Protocol],
                        default=Protocol.PAPER.value,
                        help="paper: the authors' normalisation and metrics (default); legacy: "
                             "percentile 8 bits, 31 px keypoints, 64-bin histograms")
    parser.add_argument("--histogram", choices=[h.value for h in HistogramPixels],
                        default=HistogramPixels.PATCH.value,
                        help="paper protocol: histogram every pixel of each patch, normalised to "
                             "sum 1 (default), "
                             "or its first row only, as the authors' calcHist call did (the "
                             "paper's Table II numbers)")
    parser.add_argument("--correlation", choices=[c.value for c in CorrelationPatches],
                        default=None,
                        help="correlate the two patches as stored, as the authors' "
                             "correlation(patch) did (default of --protocol paper), or after "
                             "patch 2 is turned to patch 1's orientation (default of legacy)")
    parser.add_argument("--clip-canonical", type=float, default=CLIP_CANONICAL, metavar="X",
                        help=f"paper protocol: clip canonical patches at X times their mean "
                             f"(default {CLIP_CANONICAL})")
    parser.add_argument("--clip-raw", type=float, default=CLIP_RAW, metavar="X",
                        help=f"paper protocol: clip raw patches at X times their mean "
                             f"(default {CLIP_RAW:g})")


def run(args: argparse.Namespace) -> int:
    folder = Path(args.folder)
    if not folder.is_dir():
        raise EvaluationError(f"{folder} is not a folder")
    json_path = Path(args.json) if args.json else None
    if json_path is not None:  # before the pairs are scored
        check_output(json_path, args.overwrite, EVALUATION_JSON, EvaluationError)
    options = EvaluationOptions(
        Protocol(args.protocol), HistogramPixels(args.histogram), args.clip_canonical,
        args.clip_raw, CorrelationPatches(args.correlation) if args.correlation else None)
    descriptors = not args.no_descriptors and opencv_available()
    if not args.no_descriptors and not descriptors:
        print("evaluate: OpenCV is not installed, SIFT and ORB are skipped "
              "(pip install 'sss_canonical_ros[eval]')", file=sys.stderr)
    single = any(folder.glob("*.npz"))
    if single:
        methods = [(folder.name, folder)]
    else:
        methods = method_folders(folder)
        if not methods:
            raise EvaluationError(f"{folder} holds no .npz patch pairs, nor folders of them")
    base_path = Path(args.baseline) if args.baseline else None
    if base_path is None and not single:
        base_path = dict(methods).get("raw")
    scored: list[tuple[str, Evaluation]] = []
    baseline: tuple[str, Evaluation] | None = None
    folders = [path for _, path in methods]
    outside = base_path is not None and all(p.resolve() != base_path.resolve() for p in folders)
    if outside and base_path is not None:
        folders.append(base_path)
    total = sum(len(list(p.glob("*.npz"))) for p in folders)
    with progress_bar(args, "evaluate", total, unit="pair") as bar:
        for name, path in methods:
            is_base = base_path is not None and path.resolve() == base_path.resolve()
            kind = "raw" if is_base or name == "raw" else "canonical"
            ev = evaluate_folder(path, descriptors, options, kind, bar.advance)
            scored.append((name, ev))
            if is_base:
                baseline = (name, ev)
        if base_path is not None and baseline is None:
            baseline = (f"{base_path.name} (baseline)",
                        evaluate_folder(base_path, descriptors, options, "raw", bar.advance))
    others = [m for m in scored if baseline is None or m[1] is not baseline[1]]
    if not args.quiet:
        print(format_tables(others, baseline))
    if json_path is not None:
        base_ev = baseline[1] if baseline else None
        if single:
            doc = scored[0][1].to_dict(base_ev)
        else:
            doc = {"methods": {
                name: ev.to_dict(base_ev if base_ev is not None and ev is not base_ev else None)
                for name, ev in scored
            }}
        text = json.dumps(doc, indent=1) + "\n"
        write_whole(json_path, lambda f: f.write(text), EVALUATION_JSON, args.overwrite,
                    text=True, error=EvaluationError)
    return 0
