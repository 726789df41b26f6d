"""write_survey(): a simulated survey on disk, ready for ``replay`` and ``evaluate``.

Layout of the output folder::

    bags/line_<i>/          rosbag2 (MCAP, zstd): /sss/raw (sensor_msgs/Image, one display row
                            per ping, the survey's encoding, frame "sss"), /altitude
                            (std_msgs/Float32 at each ping's stamp as log time) and /odom
                            (nav_msgs/Odometry, frame "map" ENU, every other ping: half the
                            ping rate, so the replay interpolates; docs/spec.md section 6.1)
    truth/line_<i>.npz      the line's track: stamps_ns, east, north, heading_deg, roll_deg,
                            pitch_deg per ping; with bin_truth also bin_east, bin_north
                            (pings, 2m) float64: every canonical bin's world position
    params.yaml             the node's parameters matching the simulated sonar (its own law)
    survey.yaml             the options, per-line offsets and altitudes, the seed
    reflectivity.npy        (pings, columns) float32 map; reflectivity.png, a picture of it
    correspondences.csv     ground truth, one row per keypoint and line pair (below)
    pairs/<method>/*.npz    patch pairs, method raw, none, cos, cos2, cot (same names in each)

``correspondences.csv`` columns: ``set`` (the pair's file stem), ``line1``, ``line2``, ``ping``
(row in both lines), ``y`` (m across track, positive to starboard), ``raw_column1``,
``raw_column2`` (display column in each line's raw rows) and ``canonical_column1``,
``canonical_column2`` (display column in the canonical rows of ``params.yaml``); columns are
fractional with pixel centres at integers (see ``sim/truth.py``).
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

import numpy as np
import yaml

from sss_canonical_ros.core.parameters import (
    DEFAULTS,
    NODE_NAME,
    ParameterValue,
    validate_parameters,
)
from sss_canonical_ros.core.pose import angles_to_quaternion
from sss_canonical_ros.errors import SimulationError
from sss_canonical_ros.evaluation.pairs import PAIR_NPZ, save_pair
from sss_canonical_ros.files import FileFormat, FileKind, write_whole
from sss_canonical_ros.io.bags import BagWriter
from sss_canonical_ros.io.pings import ping_image_fields
from sss_canonical_ros.render.mono8 import to_mono8, write_png
from sss_canonical_ros.sim.options import SurveyOptions, survey_to_world
from sss_canonical_ros.sim.pairs import survey_keypoints, survey_pairs
from sss_canonical_ros.sim.survey import SimulatedSurvey, SurveyLine, canonical_config
from sss_canonical_ros.sim.truth import bin_world_positions

__all__ = [
    "ALTITUDE_TOPIC",
    "FRAME_ID",
    "WORLD_FRAME",
    "check_output_dir",
    "options_parameters",
    "PING_TOPIC",
    "POSE_TOPIC",
    "survey_parameters",
    "write_line_bag",
    "write_text",
    "write_survey",
]

PING_TOPIC = "/sss/raw"
ALTITUDE_TOPIC = "/altitude"
POSE_TOPIC = "/odom"
WORLD_FRAME = "map"
FRAME_ID = "sss"
#: One pose per this many pings (a navigation rate below the ping rate).
POSE_EVERY = 2
#: The survey's files, as ``--overwrite`` knows those this package wrote.
PARAMS_YAML = FileFormat(FileKind.TEXT, (f"{NODE_NAME}:",), "parameter file of simulate")
SURVEY_YAML = FileFormat(FileKind.TEXT, ("options:",), "survey.yaml of simulate")
REFLECTIVITY_NPY = FileFormat(FileKind.NPY, name="reflectivity map of simulate")
TRUTH_NPZ = FileFormat(FileKind.NPZ, ("stamps_ns", "east", "north", "heading_deg"),
                       "truth NPZ of simulate")
CORRESPONDENCES_CSV = FileFormat(FileKind.CSV, ("set", "line1", "line2", "ping", "y"),
                                 "correspondences CSV of simulate")


def survey_parameters(survey: SimulatedSurvey) -> dict[str, ParameterValue]:
    """The node's parameters for this survey's sonar, validated like the node would."""
    return options_parameters(survey.options)


def options_parameters(options: SurveyOptions) -> dict[str, ParameterValue]:
    """The node's parameters for the sonar of ``options`` (and its poses on /odom)."""
    cfg = canonical_config(options)
    values: dict[str, object] = {
        name: getattr(cfg, name) for name in cfg.field_names() if name in DEFAULTS}
    values.update(pose_topic=POSE_TOPIC, pose_type="odometry")
    return validate_parameters(values)


def check_output_dir(out: Path, overwrite: bool) -> None:
    """Refuse a file, or a non-empty folder unless ``overwrite`` (SimulationError)."""
    if out.exists() and not out.is_dir():
        raise SimulationError(f"{out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not overwrite:
        raise SimulationError(f"{out} exists and is not empty; refusing to write into it "
                              f"(use --overwrite)")


def write_text(path: Path, text: str, fmt: FileFormat, overwrite: bool) -> None:
    """``text`` into ``path``, written whole (files.write_whole; SimulationError)."""
    write_whole(path, lambda f: f.write(text), fmt, overwrite, text=True, error=SimulationError)


def line_track(survey: SimulatedSurvey, line: SurveyLine) -> tuple[np.ndarray, np.ndarray, float]:
    """World ``(east, north)`` of each ping of ``line`` and the lines' heading (deg)."""
    opts = survey.options
    x = opts.ping_spacing * np.arange(opts.pings, dtype=np.float64)
    east, north = survey_to_world(opts, x, np.full(opts.pings, line.offset))
    return east, north, float(opts.heading_deg) % 360.0


def _write_truth(path: Path, survey: SimulatedSurvey, line: SurveyLine, bin_truth: bool,
                 overwrite: bool) -> None:
    east, north, heading = line_track(survey, line)
    n = len(line.stamps_ns)
    arrays: dict[str, np.ndarray] = {
        "stamps_ns": line.stamps_ns, "east": east, "north": north,
        "heading_deg": np.full(n, heading),
        "roll_deg": line.rolls_deg if line.rolls_deg is not None else np.zeros(n),
        "pitch_deg": line.pitches_deg if line.pitches_deg is not None else np.zeros(n),
    }
    if bin_truth:
        cfg = canonical_config(survey.options)
        m = math.ceil(cfg.max_ground_range / cfg.ground_resolution)
        arrays["bin_east"], arrays["bin_north"] = bin_world_positions(
            survey.options, line.offset, m, cfg.ground_resolution)
    write_whole(path, lambda f: np.savez(f, **arrays),  # type: ignore[arg-type]  # numpy stub
                TRUTH_NPZ, overwrite, error=SimulationError)


def write_line_bag(path: Path, line: SurveyLine, encoding: str,
                   track: tuple[np.ndarray, np.ndarray, float], *, overwrite: bool = False,
                   progress: Callable[[int], None] | None = None,
                   frame: str = WORLD_FRAME) -> None:
    """The bag of one line (module docstring): its pings, altitudes and poses along ``track``
    (``east``, ``north`` per ping, the heading) in ``frame``."""
    stamps = line.stamps_ns
    east, north, heading = track
    roll = line.rolls_deg if line.rolls_deg is not None else np.zeros(len(stamps))
    pitch = line.pitches_deg if line.pitches_deg is not None else np.zeros(len(stamps))
    last = len(stamps) - 1
    with BagWriter(path, overwrite=overwrite) as bag:
        for i, row in enumerate(line.raw):
            t = int(stamps[i])
            # The altitude first, at the ping's stamp: a reader has it when the ping comes.
            bag.write_float32(ALTITUDE_TOPIC, t, float(line.altitudes[i]))
            if i % POSE_EVERY == 0 or i == last:
                q = tuple(float(v) for v in angles_to_quaternion(heading, roll[i], pitch[i]))
                bag.write_odometry(POSE_TOPIC, t, t, frame, "base_link",
                                   float(east[i]), float(north[i]), q)
            bag.write_image(PING_TOPIC, t, t, FRAME_ID, ping_image_fields(row, encoding))
            if progress is not None and (i + 1) % 100 == 0:
                progress(100)
        if progress is not None:
            progress(len(line.raw) % 100)


def _write_correspondences(path: Path, survey: SimulatedSurvey, overwrite: bool) -> None:
    write_whole(path, lambda f: _correspondences(f, survey), CORRESPONDENCES_CSV, overwrite,
                text=True, error=SimulationError)


def _correspondences(f: IO[Any], survey: SimulatedSurvey) -> None:
    """The ground truth's rows (module docstring) as CSV into ``f``."""
    w = csv.writer(f)
    w.writerow(["set", "line1", "line2", "ping", "y", "raw_column1", "raw_column2",
                "canonical_column1", "canonical_column2"])
    for kset in survey.keypoint_sets:
        raw1, _ = survey_keypoints(survey, kset, kset.line1, canonical=False)
        raw2, _ = survey_keypoints(survey, kset, kset.line2, canonical=False)
        can1, _ = survey_keypoints(survey, kset, kset.line1, canonical=True)
        can2, _ = survey_keypoints(survey, kset, kset.line2, canonical=True)
        for k in range(len(kset.pings)):
            w.writerow([kset.name, kset.line1, kset.line2, int(kset.pings[k]),
                        f"{kset.y[k]:.4f}", f"{raw1[k, 1]:.4f}", f"{raw2[k, 1]:.4f}",
                        f"{can1[k, 1]:.4f}", f"{can2[k, 1]:.4f}"])


def _survey_metadata(survey: SimulatedSurvey) -> dict:
    opts = dataclasses.asdict(survey.options)
    opts["law"] = str(opts["law"])  # YAML's safe dumper knows no enum
    if opts["altitudes"] is not None:
        opts["altitudes"] = list(opts["altitudes"])
    return {
        "options": opts,
        "slant_resolution": survey.options.slant_resolution,
        "intensity_gain": survey.gain,
        "lines": [
            {
                "index": ln.index,
                "bag": f"bags/line_{ln.index}",
                "offset_m": ln.offset,
                "altitude_min_m": float(ln.altitudes.min()),
                "altitude_max_m": float(ln.altitudes.max()),
                "first_stamp_s": float(ln.stamps[0]),
            }
            for ln in survey.lines
        ],
        "reflectivity_map": {
            "file": "reflectivity.npy",
            "row_m": survey.seafloor.along_resolution,
            "column_m": survey.seafloor.across_resolution,
            "y_of_column_0_edge_m": survey.seafloor.y_origin,
        },
        "keypoint_sets": len(survey.keypoint_sets),
    }


def write_survey(
    survey: SimulatedSurvey,
    out_dir: str | Path,
    overwrite: bool = False,
    pairs: bool = True,
    progress: Callable[[int], None] | None = None,
    bin_truth: bool = False,
) -> dict[str, int]:
    """Write ``survey`` into ``out_dir`` (module docstring); returns pair counts per method.

    Refuses an existing non-empty folder unless ``overwrite`` (which replaces only the files
    this function writes, and the ``.npz`` files of ``pairs/<method>/``). ``progress(pings)``
    is called as bags are written and as pairs are made (twice the survey's pings in all).
    ``bin_truth`` adds every canonical bin's world position to ``truth/line_<i>.npz``.
    """
    out = Path(out_dir)
    check_output_dir(out, overwrite)
    out.mkdir(parents=True, exist_ok=True)
    params = {NODE_NAME: {"ros__parameters": survey_parameters(survey)}}
    write_text(out / "params.yaml", yaml.safe_dump(params, sort_keys=False), PARAMS_YAML,
                overwrite)
    write_text(out / "survey.yaml", yaml.safe_dump(_survey_metadata(survey), sort_keys=False),
                SURVEY_YAML, overwrite)
    write_whole(out / "reflectivity.npy", lambda f: np.save(f, survey.seafloor.reflectivity),
                REFLECTIVITY_NPY, overwrite, error=SimulationError)
    write_png(out / "reflectivity.png", to_mono8(survey.seafloor.reflectivity), overwrite=overwrite)
    _write_correspondences(out / "correspondences.csv", survey, overwrite)
    (out / "bags").mkdir(exist_ok=True)
    (out / "truth").mkdir(exist_ok=True)
    for line in survey.lines:
        _write_truth(out / "truth" / f"line_{line.index}.npz", survey, line, bin_truth,
                     overwrite)
        write_line_bag(out / "bags" / f"line_{line.index}", line, survey.options.encoding,
                       line_track(survey, line), overwrite=overwrite, progress=progress)
    counts: dict[str, int] = {}
    if pairs:
        for method, by_name in survey_pairs(survey, progress).items():
            folder = out / "pairs" / method
            folder.mkdir(parents=True, exist_ok=True)
            for stale in folder.glob("*.npz"):  # only reached with overwrite
                if PAIR_NPZ.wrote(stale):  # a pair an earlier run made; nothing else
                    stale.unlink()
            for name, pair in by_name.items():
                save_pair(folder / f"{name}.npz", pair)
            counts[method] = len(by_name)
    return counts
