#!/usr/bin/env python3
"""The terrain-aware transform against the flat model on simulated terrain (docs/terrain.md).

Each scenario is one line of ``--pings`` pings (2 x ``--samples`` samples, 60 m of slant range,
10 m altitude, law cos2, speckle, heading 37 deg) rendered by the DEM-driven simulator
(sim/terrain.py) over a textured and a uniform reflectivity; the terrain transform reads the
survey's own DEM (0.25 m cells). Measured:

1. **Placement.** Per side and 7 m band of ground range, the shift at which the canonical rows
   placed on the map (docs/spec.md section 6.1) correlate best with the true reflectivity
   (evaluation.terrain.placement_shifts: 0 is right); for the flat model also where it puts
   each sample against where it lies (flat_misplacement, from the traced geometry).
2. **Evenness.** Over the uniform floor, the coefficient of variation of the mean over 2 m
   bands of ground range (both sides), with the law cos2 and the adaptive law.

Prints the tables; ``--figures DIR`` also writes terrain_rays.png and terrain_placement.png
(``--figures-only``: just those, from a short line, for ``make figures``).

    .venv/bin/python benchmarks/study_terrain.py [--pings 300] [--samples 2048]
    .venv/bin/python benchmarks/study_terrain.py --figures docs/img --figures-only
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from sss_canonical_ros.core import CanonicalTransform
from sss_canonical_ros.core.pose import column_world_positions
from sss_canonical_ros.core.terrain_transform import TerrainTransform
from sss_canonical_ros.evaluation.terrain import band_evenness, flat_misplacement, placement_shifts
from sss_canonical_ros.render.plots import save_figure
from sss_canonical_ros.render.terrain import placement_figure, traced_rays_figure
from sss_canonical_ros.sim.options import SurveyOptions
from sss_canonical_ros.sim.survey import canonical_config
from sss_canonical_ros.sim.terrain import TerrainOptions, simulate_terrain_survey

SAND_WAVES = "6 deg across + 0.8 m sand waves"
SCENARIOS = {
    SAND_WAVES: TerrainOptions(across_slope_deg=6.0, wave_amplitude=0.8, wave_length=15.0),
    "15 deg across": TerrainOptions(across_slope_deg=15.0),
    "15 deg along": TerrainOptions(along_slope_deg=15.0),
    "15 deg diagonal (10.6 + 10.6)": TerrainOptions(across_slope_deg=10.6, along_slope_deg=10.6),
    "oblique waves + 2 m mound": TerrainOptions(across_slope_deg=4.0, wave_amplitude=0.5,
                                                wave_length=12.0, wave_angle_deg=45.0,
                                                mound_height=2.0, mound_across=-14.0),
}
GRID_M = 48.0  # ground range kept per side, m


def _options(args: argparse.Namespace, pings: int) -> SurveyOptions:
    return SurveyOptions(lines=1, pings=pings, samples=args.samples, slant_range=60.0,
                         altitudes=(10.0,), altitude_profile="constant", seed=args.seed,
                         law="cos2", heading_deg=37.0, origin_east=1000.0, origin_north=2000.0)


def _rows(survey, law: str) -> dict[str, tuple[np.ndarray, object]]:
    """Line 0 through the flat and the terrain transform: ``{model: (rows, transform)}``."""
    line = survey.lines[0]
    cfg = canonical_config(survey.options, law).replace(max_ground_range=GRID_M)
    east, north, heading = survey.track(line)
    flat = CanonicalTransform(cfg)
    terrain = TerrainTransform(cfg, survey.dem)
    rows = np.array([terrain.ping(line.raw[i], line.altitudes[i], east[i], north[i], heading).row
                     for i in range(len(line.raw))])
    return {"flat": (flat(line.raw, line.altitudes), flat), "terrain": (rows, terrain)}


def _placement(survey, rows: np.ndarray, grid) -> list:
    east, north, heading = survey.track(survey.lines[0])
    return placement_shifts(rows, grid.display_offsets, east, north,
                            np.full(len(east), heading), survey.reflectivity_at)


def _flat_error(survey, terrain: TerrainTransform) -> list:
    """The flat model's misplacement per band, over every 20th ping of the line."""
    line = survey.lines[0]
    east, north, heading = survey.track(line)
    n = survey.options.samples
    centres = (np.arange(n) + 0.5) * survey.options.slant_resolution
    per_band: dict[tuple[str, float], list] = {}
    for i in range(0, len(line.raw), 20):
        geo = terrain.geometry(n, float(line.altitudes[i]), east[i], north[i], heading)
        for b in flat_misplacement(geo.ground, centres, float(line.altitudes[i])):
            if b.near < GRID_M:
                per_band.setdefault((b.side, b.near), []).append(b)
    return [bands[0]._replace(shift=float(np.mean([b.shift for b in bands])),
                              correlation=max(b.correlation for b in bands))
            for bands in per_band.values()]


def _print_placement(name: str, bands: dict[str, list]) -> None:
    print(f"\nplacement, {name}: per band (m), shift at the best correlation (and that "
          f"correlation); flat model's misplacement")
    header = f"{'side':>9} | {'band m':>7} | {'terrain':>14} | {'flat':>14} | {'flat off':>8}"
    print(header)
    print("-" * len(header))
    error = {(b.side, b.near): b for b in bands["flat error"]}
    flat = {(b.side, b.near): b for b in bands["flat"]}
    for b in bands["terrain"]:
        f = flat.get((b.side, b.near))
        e = error.get((b.side, b.near))
        mine = f"{b.shift:+6.2f} ({b.correlation:4.2f})"
        theirs = f"{f.shift:+6.2f} ({f.correlation:4.2f})" if f else f"{'-':>14}"
        off = f"{e.shift:+8.2f}" if e else f"{'-':>8}"
        print(f"{b.side:>9} | {b.near:3.0f}-{b.far:<3.0f} | {mine} | {theirs} | {off}")


def _figures(folder: Path, args: argparse.Namespace) -> None:
    """The rays of one ping over the sand-wave terrain with a mound, and the sand-wave line's
    placement per band (a short line)."""
    terrain = SCENARIOS[SAND_WAVES].replace(mound_height=2.0, mound_across=-13.0)
    opts = _options(args, 2 if args.figures_only else 40)
    survey = simulate_terrain_survey(opts, terrain)
    line = survey.lines[0]
    east, north, heading = survey.track(line)
    cfg = canonical_config(opts).replace(max_ground_range=GRID_M)
    t = TerrainTransform(cfg, survey.dem)
    i = len(line.raw) // 2
    geo = t.geometry(opts.samples, float(line.altitudes[i]), east[i], north[i], heading)
    reach = float(np.nanmax(geo.ground)) + 1.0
    offsets = np.linspace(-reach, reach, 2001)
    x, y = column_world_positions(east[i], north[i], heading, offsets)
    z = survey.dem.heights(x, y)
    sonar_z = float(survey.dem.heights(np.array([east[i]]), np.array([north[i]]))[0]
                    + line.altitudes[i])
    centres = (np.arange(opts.samples) + 0.5) * opts.slant_resolution
    fig = traced_rays_figure(geo, offsets, z, sonar_z, centres, every=max(1, opts.samples // 48),
                             title="One ping traced over its beam plane: 6 deg across, 0.8 m "
                                   "sand waves, a 2 m mound to port")
    save_figure(fig, folder / "terrain_rays.png", overwrite=True)
    line_opts = _options(args, 120 if args.figures_only else args.pings)
    survey = simulate_terrain_survey(line_opts, SCENARIOS[SAND_WAVES])
    models = _rows(survey, "cos2")
    grid = models["terrain"][1].grid
    fig = placement_figure({
        "terrain model (correlation peak)": _placement(survey, models["terrain"][0], grid),
        "flat model (correlation peak, where > 0.4)": [
            b for b in _placement(survey, models["flat"][0], grid) if b.correlation > 0.4],
        "flat model (where it puts the samples)": _flat_error(survey, models["terrain"][1]),
    }, title=f"Placement on the sand-wave line ({SAND_WAVES}), band by band")
    save_figure(fig, folder / "terrain_placement.png", overwrite=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pings", type=int, default=300)
    parser.add_argument("--samples", type=int, default=2048)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--figures", type=Path)
    parser.add_argument("--figures-only", action="store_true")
    args = parser.parse_args()
    if args.figures:
        _figures(args.figures, args)
        if args.figures_only:
            return
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    evenness = []
    for name, terrain in SCENARIOS.items():
        t0 = time.time()
        textured = simulate_terrain_survey(_options(args, args.pings), terrain)
        models = _rows(textured, "cos2")
        grid = models["terrain"][1].grid
        bands = {m: _placement(textured, rows, grid) for m, (rows, _) in models.items()}
        bands["flat error"] = _flat_error(textured, models["terrain"][1])
        good = [b for b in bands["terrain"] if b.correlation > 0.3]
        print(f"\n{name}: terrain model, largest |shift| over {len(good)} bands (correlation "
              f"> 0.3): {max(abs(b.shift) for b in good):.3f} m; flat model misplaces by up "
              f"to {max(abs(b.shift) for b in bands['flat error']):.2f} m "
              f"({time.time() - t0:.0f} s)")
        if name == SAND_WAVES:
            _print_placement(name, bands)
        uniform = simulate_terrain_survey(_options(args, args.pings),
                                          terrain.replace(reflectivity="uniform"))
        row = [name]
        for law in ("cos2", "adaptive"):
            models = _rows(uniform, law)
            offsets = models["flat"][1].grid.display_offsets
            row += [band_evenness(models["flat"][0], offsets),
                    band_evenness(models["terrain"][0], offsets)]
        counts = models["terrain"][1].counts
        row.append(100.0 * counts.shadow_samples / max(1, counts.pings * 2 * args.samples))
        evenness.append(row)
    print("\nevenness over the uniform floor: coefficient of variation of the 2 m band means")
    header = (f"{'terrain':>31} | {'flat cos2':>9} | {'DEM cos2':>8} | {'flat adapt':>10} | "
              f"{'DEM adapt':>9} | shadow %")
    print(header)
    print("-" * len(header))
    for name, fc, tc, fa, ta, shadow in evenness:
        print(f"{name:>31} | {fc:9.3f} | {tc:8.3f} | {fa:10.3f} | {ta:9.3f} | {shadow:8.1f}")
    print(f"\nload average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
