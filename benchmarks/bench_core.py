#!/usr/bin/env python3
"""Core benchmark: single-ping latency and chunk throughput of the canonical transform.

Baseline, run in the same process: a direct per-output-bin Python loop of the paper's
Algorithm 1 (for each canonical bin, find the slant samples whose ground footprints overlap it,
weight them by overlap, normalise, sum). Prints a table of medians over several runs.

"1 ping" gives every ping a new altitude, so no geometry is reused (the ratios use it);
"held alt" repeats one altitude, as the node does between altitude fixes (the geometry of
that altitude is cached).

    .venv/bin/python benchmarks/bench_core.py [--repeats 7] [--quick]
"""

from __future__ import annotations

import argparse
import math
import os

from harness import keep_dds_on_loopback, median_time

keep_dds_on_loopback()

import numpy as np  # noqa: E402

from sss_canonical_ros.core import CanonicalConfig, CanonicalTransform, beam_k  # noqa: E402

SLANT_RANGE = 60.0  # m per side for every sample count, so the grid is the same
GROUND_RESOLUTION = 0.05


def algorithm1_loop(row: np.ndarray, h: float, cfg: CanonicalConfig, m: int) -> np.ndarray:
    """The paper's Algorithm 1, one ping, a Python loop over output bins (the baseline)."""
    n = row.shape[0] // 2
    dr, r0, dg = cfg.slant_resolution, cfg.first_sample_range, cfg.ground_resolution
    k = beam_k(cfg.beam_width_deg)
    phi0 = math.radians(cfg.depression_deg)
    g_min = h * math.tan(math.radians(cfg.nadir_angle_deg))
    r_edges = r0 + dr * np.arange(n + 1)
    r_c = r0 + dr * (np.arange(n) + 0.5)
    ground = np.sqrt(np.maximum(r_edges**2 - h * h, 0.0))
    out = np.full(2 * m, np.nan, dtype=np.float32)
    for side, samples in ((0, row[:n][::-1]), (1, row[n:])):
        corrected = np.full(n, np.nan)
        for j in range(n):  # intensity correction, sample by sample
            if r_c[j] <= h:
                continue
            theta = math.acos(h / r_c[j])
            x = k * math.sin(math.pi / 2 - theta - phi0)
            b = 1.0 if x == 0 else (math.sin(x) / x) ** 4
            corrected[j] = samples[j] / (b * math.cos(theta) ** 2)
        near, far = ground[:-1], ground[1:]
        for i in range(m):  # slant-range correction, bin by bin, as Algorithm 1 writes it
            lo, hi = max(i * dg, g_min), min((i + 1) * dg, ground[-1])
            if hi <= lo:
                continue
            # j1 = arg max_j [lo in N(j)], jn = arg min_j [hi in N(j)]: searches over the ping
            j1 = int(np.argmax((near <= lo) & (far > lo)))
            jn = int(np.argmax((near < hi) & (far >= hi))) if far[-1] >= hi else n - 1
            num = den = 0.0
            for j in range(j1, jn + 1):
                w = min(ground[j + 1], hi) - max(ground[j], lo)
                if w > 0 and not math.isnan(corrected[j]):
                    num += w * corrected[j]
                    den += w
            if den > 0:
                col = m - 1 - i if side == 0 else m + i
                out[col] = num / den
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7, help="runs per measurement (median)")
    ap.add_argument("--quick", action="store_true", help="fewer pings, for a smoke run")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    sizes = (1024, 2048, 4096, 8192, 20816)
    chunk = 200 if args.quick else 1000
    singles = 50 if args.quick else 300
    print(f"canonical transform, {SLANT_RANGE:g} m slant range per side, "
          f"{GROUND_RESOLUTION} m ground bins, law cos2, beam correction on; "
          f"median of {args.repeats} runs; load {os.getloadavg()[0]:.2f}")
    header = (f"{'samples':>9} | {'1 ping ms':>9} | {'held alt ms':>11} | {'chunk pings/s':>13} | "
              f"{'loop ms/ping':>12} | {'x loop (1 ping)':>15} | {'x loop (chunk)':>14} | "
              f"{'max rel diff':>12}")
    print(header)
    print("-" * len(header))
    for n in sizes:
        cfg = CanonicalConfig(slant_resolution=SLANT_RANGE / n, ground_resolution=GROUND_RESOLUTION,
                              lambertian_law="cos2")  # the law the loop baseline writes out
        transform = CanonicalTransform(cfg)
        rows = rng.integers(0, 65535, (chunk, 2 * n)).astype(np.uint16)
        alts = rng.uniform(5.0, 15.0, chunk)
        transform(rows[:2], alts[:2])  # fixes the grid
        m = transform.grid.n_bins

        def one_ping_loop(rows=rows, alts=alts, transform=transform):
            for i in range(singles):
                transform(rows[i], alts[i])

        def held_altitude_loop(rows=rows, alts=alts, transform=transform):
            for i in range(singles):
                transform(rows[i], alts[0])  # the node holds the newest altitude between fixes

        single = median_time(one_ping_loop, args.repeats) / singles
        held = median_time(held_altitude_loop, args.repeats) / singles
        chunked = median_time(lambda rows=rows, alts=alts, t=transform: t(rows, alts),
                               args.repeats)
        base_pings = 1 if n > 8192 else 2
        loop = median_time(
            lambda rows=rows, alts=alts, cfg=cfg, m=m, k=base_pings: [
                algorithm1_loop(rows[i], alts[i], cfg, m) for i in range(k)],
            max(3, args.repeats // 2),
        ) / base_pings
        base = [algorithm1_loop(rows[i], alts[i], cfg, m) for i in range(base_pings)]
        ours = transform(rows[:base_pings], alts[:base_pings])
        ok = np.isfinite(ours)
        assert (np.isfinite(np.array(base)) == ok).all(), "baseline and core disagree on NaN"
        rel = float(np.max(np.abs(np.array(base)[ok] - ours[ok]) / np.abs(ours[ok])))
        print(f"{'2x' + str(n):>9} | {single * 1e3:9.3f} | {held * 1e3:11.3f} | "
              f"{chunk / chunked:13,.0f} | {loop * 1e3:12.1f} | {loop / single:15,.0f} | "
              f"{loop * chunk / chunked:14,.0f} | {rel:12.1e}")
    print("targets: 2x8192 one ping <= 0.3 ms; 2x2048 chunks >= 5,000 pings/s; >= 300x the loop")


if __name__ == "__main__":
    main()
