"""The paper's evaluation: patch pairs, similarity metrics, descriptor matching, tables, figures.

>>> from sss_canonical_ros.evaluation import evaluate_folder, format_tables
>>> raw, cos2 = evaluate_folder("sim_out/pairs/raw"), evaluate_folder("sim_out/pairs/cos2")
>>> print(format_tables([("cos2", cos2)], baseline=("raw", raw)))

OpenCV (the ``eval`` extra) is needed for SIFT and ORB only; everything else is numpy.
"""

from sss_canonical_ros.evaluation.descriptors import MatchResult, match_keypoints, opencv_available
from sss_canonical_ros.evaluation.metrics import (
    chi_square,
    correlation,
    intensity_histograms,
    kl_divergence,
)
from sss_canonical_ros.evaluation.pairs import (
    PatchPair,
    extract_pair,
    load_pair,
    load_pairs,
    save_pair,
)
from sss_canonical_ros.evaluation.report import (
    Evaluation,
    PairScores,
    compare,
    evaluate_folder,
    evaluate_pairs,
    format_tables,
    score_pair,
)

__all__ = [
    "Evaluation",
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
