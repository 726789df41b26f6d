"""Lines in several headings over ONE world seafloor: ground truth for mosaics and patch pairs.

The parallel-line survey (``sim.survey``) lays its lines on one seafloor grid along track; here
the seafloor is a map in world coordinates (east, north; ``WorldMap``: the simulator's
reflectivity texture and blocks, ``sim.seafloor``), and every line crosses its centre in its own
heading. Each line's along/across grid is resampled from the map (bilinear reflectivity,
nearest block height, so shadows fall away from each line's own track) and goes through the
simulator's forward model (``sim.forward.simulate_line``: beam pattern, the options' Lambertian
law, speckle, quantisation). So two lines see the same seafloor from different directions, and
the map's reflectivity is the truth a mosaic must reproduce (up to one gain).

Each line's pose is exact: straight track through ``centre`` at ``ping_spacing`` m per ping,
heading constant, and a roll sinusoid of ``roll_amplitude_deg`` that the forward model applies
(each side's beam tilted, ``simulate_line(..., rolls_deg=)``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sss_canonical_ros.core.pose import angles_to_quaternion
from sss_canonical_ros.io.bags import BagWriter
from sss_canonical_ros.io.pings import ping_image_fields
from sss_canonical_ros.sim.forward import intensity_gain, simulate_line
from sss_canonical_ros.sim.options import SurveyOptions
from sss_canonical_ros.sim.seafloor import Seafloor, make_seafloor
from sss_canonical_ros.sim.survey import line_altitudes

__all__ = [
    "CrossingLine",
    "CrossingSurvey",
    "WorldMap",
    "crossing_parameters",
    "simulate_crossing",
    "write_crossing_bags",
]

ODOM_TOPIC = "/odom"


@dataclass(frozen=True)
class WorldMap:
    """Reflectivity and block heights on a north-up world grid: cell ``(i, j)`` has its
    south-west corner at ``(west + j*res, south + i*res)`` (row 0 is the southernmost)."""

    reflectivity: np.ndarray
    height: np.ndarray
    west: float
    south: float
    resolution: float

    def sample(self, e: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bilinear reflectivity and nearest height at world points (clamped at the edges)."""
        res = self.resolution
        u = (np.asarray(e) - self.west) / res - 0.5
        v = (np.asarray(n) - self.south) / res - 0.5
        rows, cols = self.reflectivity.shape
        u, v = np.clip(u, 0, cols - 1.001), np.clip(v, 0, rows - 1.001)
        j, i = np.floor(u).astype(np.intp), np.floor(v).astype(np.intp)
        fu, fv = u - j, v - i
        r = self.reflectivity
        refl = ((1 - fv) * ((1 - fu) * r[i, j] + fu * r[i, j + 1])
                + fv * ((1 - fu) * r[i + 1, j] + fu * r[i + 1, j + 1]))
        height = self.height[np.rint(v).astype(np.intp), np.rint(u).astype(np.intp)]
        return refl.astype(np.float32), height.astype(np.float32)

    def mean_over(self, west: float, north: float, res: float, shape: tuple[int, int]
                  ) -> np.ndarray:
        """The map's mean reflectivity over each pixel of a north-up raster (sub-sampled)."""
        k = max(1, int(round(res / self.resolution)))
        h, w = shape
        sub = (np.arange(k) + 0.5) / k
        e = west + (np.arange(w)[:, None] + sub[None, :]).ravel() * res
        n = north - (np.arange(h)[:, None] + sub[None, :]).ravel() * res
        ee, nn = np.meshgrid(e, n)
        refl, _ = self.sample(ee, nn)
        return refl.reshape(h, k, w, k).mean(axis=(1, 3))


@dataclass(frozen=True)
class CrossingLine:
    """One line: raw display rows and, per ping, altitude, stamp and exact pose."""

    name: str
    raw: np.ndarray
    altitudes: np.ndarray
    stamps_ns: np.ndarray
    east: np.ndarray
    north: np.ndarray
    heading_deg: np.ndarray
    roll_deg: np.ndarray


@dataclass(frozen=True)
class CrossingSurvey:
    """The options, the world map, the lines, and the forward model's gain."""

    options: SurveyOptions
    world: WorldMap
    lines: tuple[CrossingLine, ...]
    gain: float


def _line_seafloor(world: WorldMap, east: np.ndarray, north: np.ndarray, heading: float,
                   reach: float, res: float) -> tuple[Seafloor, int]:
    """The line's along/across grid resampled from the map; and its track's column."""
    pad = int(math.ceil(reach / res)) + 2
    y = (np.arange(2 * pad) - pad + 0.5) * res  # cell centres, track on the edge of cell `pad`
    psi = math.radians(heading)
    e = east[:, None] + y[None, :] * math.cos(psi)
    n = north[:, None] - y[None, :] * math.sin(psi)
    refl, height = world.sample(e, n)
    along = float(np.hypot(east[1] - east[0], north[1] - north[0])) if east.size > 1 else res
    floor = Seafloor(refl, height, along, res, -pad * res)
    return floor, floor.column_of(0.0)


def simulate_crossing(options: SurveyOptions, headings_deg: tuple[float, ...] = (0.0, 60.0, 120.0),
                      centre: tuple[float, float] = (500000.0, 6400000.0),
                      roll_amplitude_deg: float = 3.0, roll_period_s: float = 12.0
                      ) -> CrossingSurvey:
    """Lines of ``options.pings`` pings through ``centre``, one per heading (module docstring).

    ``options.lines`` must equal the number of headings (it gives each line its altitude);
    ``options.blocks`` blocks are scattered over the map.
    """
    if options.lines != len(headings_deg):
        raise ValueError(f"options.lines ({options.lines}) must be the number of headings "
                         f"({len(headings_deg)})")
    rng = np.random.default_rng(np.random.SeedSequence(options.seed).spawn(1)[0])
    length = options.pings * options.ping_spacing
    reach = options.slant_range
    half = 0.5 * length + reach + 2.0
    res = options.map_resolution
    cells = int(math.ceil(2 * half / res))
    block_scale = (2 * half) ** 2 / (length * 2 * reach)
    floor = make_seafloor(cells, 0.0, 2 * half, res, res,
                          int(round(options.blocks * block_scale)), rng)
    world = WorldMap(floor.reflectivity, floor.height, centre[0] - half, centre[1] - half, res)
    lines = []
    start = round(options.start_time * 1e9)
    dt = round(options.ping_interval * 1e9)
    for i, heading in enumerate(headings_deg):
        psi = math.radians(heading)
        s = (np.arange(options.pings) - (options.pings - 1) / 2.0) * options.ping_spacing
        east = centre[0] + s * math.sin(psi)
        north = centre[1] + s * math.cos(psi)
        stamps = start + i * (options.pings * dt + 120 * 10**9) + dt * np.arange(options.pings)
        t = (stamps - stamps[0]) / 1e9
        roll = roll_amplitude_deg * np.sin(2 * math.pi * t / roll_period_s + i)
        seafloor, column = _line_seafloor(world, east, north, heading, reach, res)
        alts = line_altitudes(options, i)
        line_rng = np.random.default_rng(np.random.SeedSequence([options.seed, i]))
        raw = simulate_line(seafloor, column, alts, options, line_rng, rolls_deg=roll)
        lines.append(CrossingLine(f"line_{i}_{heading:g}deg", raw, alts, stamps.astype(np.int64),
                                  east, north, np.full(options.pings, heading % 360.0), roll))
    return CrossingSurvey(options, world, tuple(lines), intensity_gain(options))


def write_crossing_bags(survey: CrossingSurvey, folder: str | Path, crs: str = "EPSG:32633"
                        ) -> list[Path]:
    """One rosbag2 folder per line: ``/sss/raw``, ``/altitude`` and ``/odom`` (frame ``crs``).

    Returns the bag folders; the parameters a replay needs are
    :func:`crossing_parameters`.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for line in survey.lines:
        path = folder / line.name
        with BagWriter(path) as bag:
            for k, row in enumerate(line.raw):
                t = int(line.stamps_ns[k])
                q = tuple(float(v) for v in angles_to_quaternion(
                    float(line.heading_deg[k]), float(line.roll_deg[k]), 0.0))
                bag.write_odometry(ODOM_TOPIC, t, t, crs, "base_link", float(line.east[k]),
                                   float(line.north[k]), q)
                bag.write_float32("/altitude", t, float(line.altitudes[k]))
                bag.write_image("/sss/raw", t, t, "sss", ping_image_fields(row,
                                                                          survey.options.encoding))
        out.append(path)
    return out


def crossing_parameters(survey: CrossingSurvey) -> dict[str, object]:
    """The node parameters matching the simulated sonar, with the pose topic."""
    o = survey.options
    return {"slant_resolution": o.slant_resolution, "ground_resolution": o.ground_resolution,
            "max_ground_range": o.slant_range, "lambertian_law": str(o.law),
            "beam_width_deg": o.beam_width_deg, "depression_deg": o.depression_deg,
            "nadir_angle_deg": o.nadir_angle_deg, "pose_topic": ODOM_TOPIC,
            "pose_type": "odometry"}
