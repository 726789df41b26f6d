"""A flat-seafloor sidescan survey simulator with known ground truth.

A textured reflectivity map (several scales) with bright raised blocks that cast acoustic
shadows is surveyed by parallel lines at different across-track offsets and altitudes, so one
patch of seafloor is seen near nadir from one line and at far range from another. The forward
model is the paper's, through the core's own beam pattern and Lambertian law: reflectivity x
beam pattern x law x speckle, integrated over each slant sample's ground footprint, quantised
to the raw encoding. The lines may head anywhere in the world and the vehicle may roll (which
tilts each side's beam) and pitch; the bags carry its pose on /odom, truth/ its track (and with
``bin_truth`` every canonical bin's world position; docs/pose.md). Deterministic for a seed.

>>> import tempfile
>>> from pathlib import Path
>>> from sss_canonical_ros.sim import SurveyOptions, simulate_survey, write_survey
>>> survey = simulate_survey(SurveyOptions(lines=2, pings=50, samples=256, seed=1))
>>> survey.lines[0].raw.shape, survey.lines[0].altitudes.shape
((50, 512), (50,))
>>> out = Path(tempfile.mkdtemp()) / "sim"
>>> _ = write_survey(survey, out)   # bags, params.yaml, map, ground truth, patch pairs
>>> sorted(p.name for p in (out / "bags").iterdir())
['line_0', 'line_1']
"""

from sss_canonical_ros.sim.options import (
    ALTITUDE_PROFILES,
    ENCODINGS,
    SurveyOptions,
    survey_to_world,
)
from sss_canonical_ros.sim.pairs import PAIR_METHODS, canonical_images, survey_pairs
from sss_canonical_ros.sim.seafloor import Seafloor, make_seafloor
from sss_canonical_ros.sim.survey import (
    SimulatedSurvey,
    SurveyLine,
    canonical_config,
    line_altitudes,
    line_attitude,
    simulate_survey,
)
from sss_canonical_ros.sim.truth import (
    KeypointSet,
    bin_world_positions,
    canonical_columns,
    raw_columns,
)
from sss_canonical_ros.sim.writer import survey_parameters, write_survey

__all__ = [
    "ALTITUDE_PROFILES",
    "ENCODINGS",
    "PAIR_METHODS",
    "KeypointSet",
    "Seafloor",
    "SimulatedSurvey",
    "SurveyLine",
    "SurveyOptions",
    "bin_world_positions",
    "canonical_columns",
    "canonical_config",
    "canonical_images",
    "line_altitudes",
    "line_attitude",
    "make_seafloor",
    "raw_columns",
    "simulate_survey",
    "survey_pairs",
    "survey_parameters",
    "survey_to_world",
    "write_survey",
]
