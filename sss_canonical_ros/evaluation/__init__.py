"""The paper's evaluation: patch pairs, similarity metrics, descriptor matching, tables, figures.

>>> from sss_canonical_ros.evaluation import evaluate_folder, format_tables
>>> raw = evaluate_folder("sim_out/pairs/raw", representation="raw")  # doctest: +SKIP
>>> cos2 = evaluate_folder("sim_out/pairs/cos2")  # doctest: +SKIP
>>> print(format_tables([("cos2", cos2)], baseline=("raw", raw)))  # doctest: +SKIP

Scoring follows the authors' protocol by default (``protocol``: 8 bits clipped at 2.1 / 3 x the
patch mean, 16 px keypoints, OpenCV's histogram distances on whole patches, the correlation of
the patches as stored) after both patches of a pair are brought to one orientation
(``orientation``) for the descriptors and histograms; ``EvaluationOptions(Protocol.LEGACY)``
keeps the
earlier variant. OpenCV (the ``eval`` extra) is needed for SIFT and ORB only; everything else
is numpy.
"""

from sss_canonical_ros.evaluation.descriptors import MatchResult, match_keypoints, opencv_available
from sss_canonical_ros.evaluation.metrics import (
    chi_square,
    correlation,
    intensity_histograms,
    kl_divergence,
)
from sss_canonical_ros.evaluation.orientation import orient_pair, pair_rotation_deg
from sss_canonical_ros.evaluation.pairs import (
    PatchPair,
    extract_pair,
    load_pair,
    load_pairs,
    save_pair,
)
from sss_canonical_ros.evaluation.protocol import (
    CorrelationPatches,
    HistogramPixels,
    Protocol,
    to_8bit,
)
from sss_canonical_ros.evaluation.report import (
    Comparison,
    Evaluation,
    EvaluationOptions,
    Improvement,
    PairScores,
    compare,
    evaluate_folder,
    evaluate_pairs,
    format_tables,
    score_pair,
)

__all__ = [
    "Comparison",
    "CorrelationPatches",
    "Evaluation",
    "EvaluationOptions",
    "HistogramPixels",
    "Improvement",
    "Protocol",
    "orient_pair",
    "pair_rotation_deg",
    "to_8bit",
    "MatchResult",
    "PairScores",
    "PatchPair",
    "chi_square",
    "compare",
    "correlation",
    "evaluate_folder",
    "evaluate_pairs",
    "extract_pair",
    "format_tables",
    "intensity_histograms",
    "kl_divergence",
    "load_pair",
    "load_pairs",
    "match_keypoints",
    "opencv_available",
    "save_pair",
    "score_pair",
]
