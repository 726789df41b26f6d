#!/usr/bin/env python3
"""Beyond the paper: what the adaptive law, the sonar altitude and the mapping cost per ping.

Baseline, run in the same process: the fixed law ``cos2`` through the same transform. Pings of
2 x 1024 uint16 samples (the XTF survey's size) with altitudes varying ping to ping, so no
geometry is cached. Prints medians over several runs and the ratio to the baseline.

    .venv/bin/python benchmarks/bench_issue6.py [--repeats 7] [--pings 400]
"""

from __future__ import annotations

import argparse

import numpy as np
from harness import keep_dds_on_loopback, median_time

# No benchmark here starts rclpy; were one to, DDS would stay on loopback.
keep_dds_on_loopback()

from sss_canonical_ros.core import (  # noqa: E402
    CanonicalConfig,
    CanonicalTransform,
    PingMapping,
    SonarAltitudeEstimator,
)

N = 1024
DR = 30.0 / N


def _pings(count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    alts = 5.0 + np.sin(np.arange(count) / 30.0)
    r = (np.arange(N) + 0.5) * DR
    rows = np.empty((count, 2 * N), dtype=np.uint16)
    for i, h in enumerate(alts):
        floor = (r > 1.16 * h) * 3000.0
        side = 60 * rng.exponential(1.0, (2, N)) + floor * rng.gamma(4.0, 0.25, (2, N))
        side[:, :6] = 32767
        rows[i] = np.concatenate([side[0][::-1], side[1]]).clip(0, 65535)
    return rows, alts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--pings", type=int, default=400)
    args = parser.parse_args()
    rows, alts = _pings(args.pings, np.random.default_rng(0))
    cfg = CanonicalConfig(slant_resolution=DR, ground_resolution=0.05)
    adaptive = cfg.replace(lambertian_law="adaptive")
    k = args.pings

    def stream(c: CanonicalConfig):
        def go():
            t = CanonicalTransform(c)
            for row, h in zip(rows, alts, strict=True):
                t(row, h)
        return go

    def chunk(c: CanonicalConfig):
        return lambda: CanonicalTransform(c)(rows, alts)

    def sonar():
        est = SonarAltitudeEstimator(cfg)
        for row in rows:
            est(row)

    mapping = PingMapping(cfg, N)
    cols = np.random.default_rng(1).uniform(0, 2 * N, (k, 50))

    def mapped():
        mapping.canonical_to_raw(mapping.raw_to_canonical(cols, alts[:, None]).column,
                                 alts[:, None])

    print(f"{k} pings of 2 x {N} uint16 samples, median of {args.repeats} runs (load: see "
          "uptime)")
    print(f"{'case':<34} {'us/ping':>9} {'ratio':>7}")
    base_stream = median_time(stream(cfg), args.repeats) / k * 1e6
    base_chunk = median_time(chunk(cfg), args.repeats) / k * 1e6
    cases = [
        ("cos2, streamed (baseline)", base_stream, base_stream),
        ("adaptive, streamed", median_time(stream(adaptive), args.repeats) / k * 1e6, base_stream),
        ("cos2, one chunk (baseline)", base_chunk, base_chunk),
        ("adaptive, one chunk", median_time(chunk(adaptive), args.repeats) / k * 1e6, base_chunk),
        ("sonar altitude estimator", median_time(sonar, args.repeats) / k * 1e6, base_stream),
        ("mapping 50 points both ways", median_time(mapped, args.repeats) / k * 1e6, base_stream),
    ]
    for name, t, ref in cases:
        print(f"{name:<34} {t:9.1f} {t / ref:7.2f}")
    print("ratios: to the cos2 baseline of the same kind (streamed for the last two)")

if __name__ == "__main__":
    main()
