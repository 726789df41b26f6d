#!/usr/bin/env python3
"""Terrain benchmark: what the DEM costs per ping against the flat transform, same run.

Per ping, the flat transform (core.transform.CanonicalTransform, each ping its own altitude, as
replay interpolates them) and the terrain transform (core.terrain_transform.TerrainTransform:
the DEM sampled in the ping's beam plane, every sample traced, the same resampling) back to
back, the order alternating by round so that the load of a shared machine falls on both
alike; medians of ``--repeats`` rounds of ``--pings`` pings, in CPU time of this process. The
DEM is read from a GeoTIFF (io.bathymetry.Bathymetry, its blocks cached, as a replay reads
it) over three terrains: flat, a sand-wave line (6 deg across, 0.8 m sand waves of 15 m,
crests along the track: shadows on their far faces), and a 15 deg plane. The pings run along
the DEM at 0.1 m a ping with their own altitudes; 60 m of slant range, 0.05 m bins.

    .venv/bin/python benchmarks/bench_terrain.py [--repeats 9] [--pings 100] [--law cos2]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import tempfile
import time
from pathlib import Path

from harness import keep_dds_on_loopback

keep_dds_on_loopback()

import numpy as np  # noqa: E402

from sss_canonical_ros.core import CanonicalConfig, CanonicalTransform  # noqa: E402
from sss_canonical_ros.core.elevation import GridElevation  # noqa: E402
from sss_canonical_ros.core.terrain_transform import TerrainTransform  # noqa: E402
from sss_canonical_ros.io.bathymetry import Bathymetry, write_dem_geotiff  # noqa: E402

SLANT_RANGE = 60.0
TERRAINS = {
    "flat": lambda x, y: -40.0 + 0.0 * x,
    "6deg + 0.8 m waves": lambda x, y: (-40.0 - math.tan(math.radians(6.0)) * y
                                       + 0.8 * np.sin(2 * np.pi * y / 15.0)),
    "15deg plane": lambda x, y: -40.0 - math.tan(math.radians(15.0)) * y,
}


def _dem(folder: Path, name: str, cell: float) -> Path:
    """A DEM 140 m across (the track along x at y = 0, heading east) and 200 m along."""
    grid = GridElevation.from_function(TERRAINS[name], (-20.0, -70.0, 180.0, 70.0), cell)
    return write_dem_geotiff(folder / f"{name.split()[0]}.tif", grid)


def _round(flat: CanonicalTransform, terrain: TerrainTransform, rows: np.ndarray,
           altitudes: np.ndarray, terrain_first: bool) -> tuple[float, float]:
    clock = time.process_time
    spent_flat = spent_terrain = 0.0
    for i, (row, h) in enumerate(zip(rows, altitudes, strict=True)):
        x = 10.0 + 0.1 * i
        if terrain_first:
            t0 = clock()
            terrain.ping(row, h, x=x, y=0.0, heading_deg=90.0)
            t1 = clock()
            flat(row, h)
            t2 = clock()
            spent_terrain += t1 - t0
            spent_flat += t2 - t1
        else:
            t0 = clock()
            flat(row, h)
            t1 = clock()
            terrain.ping(row, h, x=x, y=0.0, heading_deg=90.0)
            t2 = clock()
            spent_flat += t1 - t0
            spent_terrain += t2 - t1
    return spent_flat / len(rows), spent_terrain / len(rows)


def measure(n: int, dem_path: Path, args: argparse.Namespace) -> tuple[float, float, float]:
    """Median flat and terrain ms per ping, and the median of the rounds' ratios."""
    rng = np.random.default_rng(n)
    rows = rng.integers(0, 65535, (args.pings, 2 * n)).astype(np.uint16)
    altitudes = 9.5 + rng.uniform(0.0, 1.0, args.pings)
    cfg = CanonicalConfig(slant_resolution=SLANT_RANGE / n, ground_resolution=0.05,
                          lambertian_law=args.law)
    flat_ms, terrain_ms, ratios = [], [], []
    with Bathymetry(dem_path, None) as dem:
        flat, terrain = CanonicalTransform(cfg), TerrainTransform(cfg, dem)
        _round(flat, terrain, rows[:10], altitudes[:10], False)  # warm: caches, grid
        for k in range(args.repeats):
            f, t = _round(flat, terrain, rows, altitudes, terrain_first=bool(k % 2))
            flat_ms.append(1e3 * f)
            terrain_ms.append(1e3 * t)
            ratios.append(t / f)
    return statistics.median(flat_ms), statistics.median(terrain_ms), statistics.median(ratios)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--pings", type=int, default=100)
    parser.add_argument("--law", default="cos2")
    parser.add_argument("--samples", default="1024,2048,4096")
    parser.add_argument("--cell", type=float, default=0.5, help="the DEM's cell, m")
    args = parser.parse_args()
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(f"law {args.law}, DEM cell {args.cell} m (GeoTIFF, io.bathymetry), CPU ms per ping, "
          f"median of {args.repeats} rounds of {args.pings} pings")
    header = f"{'terrain':>20} | {'samples':>7} | {'flat ms':>7} | {'terrain ms':>10} | ratio"
    print(header)
    print("-" * len(header))
    with tempfile.TemporaryDirectory() as folder:
        for name in TERRAINS:
            path = _dem(Path(folder), name, args.cell)
            for n in (int(v) for v in args.samples.split(",")):
                f, t, ratio = measure(n, path, args)
                print(f"{name:>20} | {'2x' + str(n):>7} | {f:7.3f} | {t:10.3f} | {ratio:5.2f}")
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
