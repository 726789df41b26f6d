"""Replay throughput: a generated bag of 2 x 4096 mono16 pings (with altitude) end to end.

    .venv/bin/python benchmarks/bench_replay.py                 # 10,000 pings (~170 MB bag)
    .venv/bin/python benchmarks/bench_replay.py --pings 125000  # the ~2 GB bag
    .venv/bin/python benchmarks/bench_replay.py --samples 1024 --encoding mono8  # 2 x 1024 uint8

Also replays with ``--png`` and ``--npz`` (the outputs besides the bag) and prints their rate
as a ratio of the bag-only rate, by wall time and by CPU time (user + system of the replay's
process: on a machine shared with other work the CPU ratio is the steadier one).

Prints the bag size, pings/s with the time split into decode (read + deserialise + decode +
altitude association), transform and write (serialise + compress + write), and the peak memory
(ru_maxrss, each replay in a fresh child process) against a naive baseline run in this
process on the same bag: every ping read through ``read_survey``, transformed on its own with
``canonicalize`` (a new transform per ping) and written. Rounds are interleaved so that the
load of a shared machine falls on every variant alike. Every file is made in a temporary
folder under ``--workdir`` and deleted.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from harness import keep_dds_on_loopback

# No benchmark here starts rclpy; were one to, DDS would stay on loopback.
keep_dds_on_loopback()

N_SAMPLES = 4096
RATE_HZ = 10.0
#: encoding -> (sample type, full scale of the speckle)
ENCODINGS = {"mono16": ("<u2", 30000.0), "mono8": ("u1", 115.0)}


def _generate(path: Path, n_pings: int, seed: int = 0, n_samples: int = N_SAMPLES,
              encoding: str = "mono16") -> None:
    """A survey like a real one: speckle over a range profile, a dark water column."""
    from sss_canonical_ros.io.bags import BagWriter

    rng = np.random.default_rng(seed)
    t0 = 1_700_000_000 * 1_000_000_000
    dt = int(1e9 / RATE_HZ)
    dtype, scale = ENCODINGS[encoding]
    top = float(np.iinfo(np.dtype(dtype)).max)
    profile = np.concatenate([np.linspace(1, 0.2, n_samples), np.linspace(0.2, 1, n_samples)])
    with BagWriter(path) as bag:
        for lo in range(0, n_pings, 500):
            k = min(500, n_pings - lo)
            speckle = rng.rayleigh(0.4, size=(k, 2 * n_samples))
            rows = np.clip(speckle * profile * scale, 0, top).astype(dtype)
            for i in range(k):
                t = t0 + (lo + i) * dt
                row = rows[i]
                fields = {"height": 1, "width": row.shape[0], "encoding": encoding,
                          "is_bigendian": 0, "step": row.nbytes, "data": row.view(np.uint8)}
                bag.write_image("/sss/raw", t, t, "sss", fields)
                if (lo + i) % 2 == 0:  # altitude at 5 Hz
                    bag.write_float32("/altitude", t + dt // 3, 20.0 + np.sin((lo + i) / 300.0))


def _cpu_seconds() -> float:
    """User + system time of this process and of its waited-for children, s."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _replay_child(bag: str, out: str, jobs: int, outputs: bool) -> None:
    """Run in a fresh process so that ru_maxrss is the replay's own peak (and its workers')."""
    from sss_canonical_ros.io.survey import SurveySource
    from sss_canonical_ros.replay import replay

    params = {"slant_resolution": 0.03, "ground_resolution": 0.05}
    files = {"png": f"{out}.png", "npz": f"{out}.npz"} if outputs else {}
    cpu0 = _cpu_seconds()
    s = replay(SurveySource(bag, params), out, jobs=jobs, **files)  # type: ignore[arg-type]
    cpu = _cpu_seconds() - cpu0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    worker = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    sec = s.seconds
    print(f"{s.pings_read} {s.pings_written} {s.total_seconds} {sec['decode']} "
          f"{sec['transform']} {sec['write']} {peak} {worker} {cpu}")


def _baseline(bag: Path, limit: int) -> tuple[int, float]:
    """Naive: decode and canonicalize each ping on its own (no chunks, no caching)."""
    from sss_canonical_ros.core import CanonicalConfig, canonicalize
    from sss_canonical_ros.io.bags import BagWriter
    from sss_canonical_ros.io.pings import canonical_image_fields
    from sss_canonical_ros.io.survey import SurveySource, read_survey

    cfg = CanonicalConfig(slant_resolution=0.03, ground_resolution=0.05)
    out = bag.parent / "baseline_out"
    start = time.perf_counter()
    n = 0
    with BagWriter(out, overwrite=True) as writer:
        for p in read_survey(SurveySource(bag, {"slant_resolution": 0.03})):
            if p.ok:
                row = canonicalize(p.row, p.altitude, cfg)
                writer.write_image("/sss/canonical", p.log_time_ns, p.stamp_ns, p.frame_id,
                                   canonical_image_fields(row))
            n += 1
            if n >= limit:
                break
    elapsed = time.perf_counter() - start
    shutil.rmtree(out)
    return n, elapsed


def _child(bag: Path, out: Path, jobs: int, outputs: bool = False) -> list[float]:
    res = subprocess.run(
        [sys.executable, __file__, "--child", str(bag), str(out), str(jobs), str(int(outputs))],
        check=True, capture_output=True, text=True,
        env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])},
    )
    return [float(x) for x in res.stdout.split()]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pings", type=int, default=10_000)
    ap.add_argument("--samples", type=int, default=N_SAMPLES, help="samples per side")
    ap.add_argument("--encoding", choices=tuple(ENCODINGS), default="mono16")
    ap.add_argument("--repeat", type=int, default=3, help="rounds (medians reported)")
    ap.add_argument("--baseline-pings", type=int, default=None,
                    help="pings the baseline replays (default: all)")
    ap.add_argument("--workdir", type=Path, default=Path(tempfile.gettempdir()))
    args = ap.parse_args()

    work = Path(tempfile.mkdtemp(prefix="bench_replay_", dir=args.workdir))
    try:
        bag = work / "bag"
        t = time.perf_counter()
        _generate(bag, args.pings, n_samples=args.samples, encoding=args.encoding)
        gen = time.perf_counter() - t
        size = sum(f.stat().st_size for f in bag.rglob("*") if f.is_file())
        print(f"bag: {args.pings} pings of 2 x {args.samples} {args.encoding} + altitude, "
              f"{size / 1e6:.0f} MB (MCAP, zstd), generated in {gen:.1f} s")
        variants = {"1": (1, False), "2": (2, False), "outputs": (1, True)}
        runs: dict[str, list[list[float]]] = {k: [] for k in (*variants, "baseline")}
        out_size = 0
        png_size = npz_size = 0
        # Interleaved rounds, so that the machine's load falls on every variant alike.
        for _ in range(args.repeat):
            for name, (jobs, outputs) in variants.items():
                out = work / "out"
                runs[name].append(_child(bag, out, jobs, outputs))
                out_size = sum(f.stat().st_size for f in out.rglob("*") if f.is_file())
                shutil.rmtree(out)
                if outputs:
                    png, npz = Path(f"{out}.png"), Path(f"{out}.npz")
                    png_size, npz_size = png.stat().st_size, npz.stat().st_size
                    png.unlink()
                    npz.unlink()
            runs["baseline"].append(list(_baseline(bag, args.baseline_pings or args.pings)))
        med = {k: [statistics.median(c) for c in zip(*v, strict=True)] for k, v in runs.items()}
        n_base, t_base = med["baseline"]
        base_rate = n_base / t_base
        print(f"output: {med['1'][1]:.0f} canonical rows, {out_size / 1e6:.0f} MB; with --png "
              f"{png_size / 1e6:.1f} MB and --npz {npz_size / 1e6:.0f} MB")
        print()
        print(f"| run (median of {args.repeat}) | pings | time s | pings/s | vs baseline "
              "| decode s | transform s | write s | CPU s | peak RSS MB (main / each worker) |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        print(f"| naive: per-ping canonicalize | {n_base:.0f} | {t_base:.2f} | "
              f"{base_rate:.0f} | 1.0x | | | | | |")
        labels = {"1": "replay --jobs 1", "2": "replay --jobs 2",
                  "outputs": "replay --jobs 1 --png --npz"}
        for name, label in labels.items():
            read, _, total, dec, tr, wr, peak, worker, cpu = med[name]
            rate = read / total
            workers = f" / {worker:.0f}" if name == "2" else ""
            print(f"| {label} | {read:.0f} | {total:.2f} | {rate:.0f} | "
                  f"{rate / base_rate:.2f}x | {dec:.2f} | {tr:.2f} | {wr:.2f} | {cpu:.2f} | "
                  f"{peak:.0f}{workers} |")
        # The same ratio per round (the rounds are interleaved), then its median.
        wall = [(b[0] / b[2]) / (a[0] / a[2]) for a, b in zip(runs["1"], runs["outputs"],
                                                              strict=True)]
        cpu = [a[8] / b[8] for a, b in zip(runs["1"], runs["outputs"], strict=True)]
        print(f"\n--png --npz keep {statistics.median(wall):.0%} of the bag-only rate by wall "
              f"time, {statistics.median(cpu):.0%} by CPU time (median over rounds)")
        print(f"load average: {os.getloadavg()[0]:.2f} (1 min), {os.cpu_count()} cores")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 6 and sys.argv[1] == "--child":
        _replay_child(sys.argv[2], sys.argv[3], int(sys.argv[4]), bool(int(sys.argv[5])))
        sys.exit(0)
    sys.exit(main())
