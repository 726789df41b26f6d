"""Batch scaling: 16 simulated files of 5,000 pings (2 x 1024 mono16 samples) through
``sss-canonical batch`` on an embedded Dask cluster of 1 and of 2 workers.

    .venv/bin/python benchmarks/bench_batch.py                   # 16 x 5,000 pings
    .venv/bin/python benchmarks/bench_batch.py --files 4 --pings 1000 --repeat 1   # a quick look

The simulator makes ``--lines`` distinct lines (sss_canonical_ros.sim); the archive holds
``--files`` copies of them (line_00, line_01, ...: the same work per file, as in a survey of
similar lines). The baseline, in this process, replays the files one after the other with
``replay`` (no Dask). Each batch run starts its own cluster; "tasks s" is the time from the
cluster being up to the last file done (the scaling), "total s" includes starting and closing
the cluster. Rounds are interleaved (1 worker, 2 workers, baseline) so that the load of a
shared machine falls on each alike; medians are printed with the load average next to them.
Everything is written under a temporary folder in ``--workdir`` and deleted.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

from harness import keep_dds_on_loopback

keep_dds_on_loopback()


def _simulate(folder: Path, lines: int, pings: int, samples: int) -> Path:
    from sss_canonical_ros.commands.main import main

    code = main(["simulate", "-o", str(folder), "--lines", str(lines), "--pings", str(pings),
                 "--samples", str(samples), "--no-pairs", "-q"])
    if code != 0:
        raise SystemExit(f"simulate failed ({code})")
    return folder


def _archive(sim: Path, archive: Path, files: int, lines: int) -> list[Path]:
    archive.mkdir()
    out = []
    for k in range(files):
        dst = archive / f"line_{k:02d}"
        shutil.copytree(sim / "bags" / f"line_{k % lines}", dst)
        out.append(dst)
    return out


def _batch(archive: Path, out: Path, params: dict, workers: int) -> tuple[float, float, int]:
    """(total s, tasks s, pings read) of one batch on a fresh cluster of ``workers``."""
    from sss_canonical_ros.batch import Status, batch
    from sss_canonical_ros.io.survey import SurveySource

    up: list[float] = []
    done: list[float] = []

    def progress(files_done: int, files: int, read: int, total: int | None) -> None:
        if files_done == files and not done:
            done.append(time.perf_counter())

    t0 = time.perf_counter()
    summary = batch(SurveySource([archive], params), out, workers=workers, progress=progress,
                    on_start=lambda s: up.append(time.perf_counter()))
    total = time.perf_counter() - t0
    tasks = done[0] - up[0]
    bad = [e for e in summary.manifest.entries if e.status is not Status.OK]
    if bad:
        raise SystemExit(f"{len(bad)} inputs failed: {bad[0].reason}")
    return total, tasks, sum(e.pings_read for e in summary.manifest.entries)


def _sequential(files: list[Path], out: Path, params: dict) -> tuple[float, int]:
    from sss_canonical_ros.io.survey import SurveySource
    from sss_canonical_ros.replay import replay

    out.mkdir()
    t0 = time.perf_counter()
    pings = 0
    for f in files:
        s = replay(SurveySource(f, params), out / f.name / "canonical", npz=_npz(out / f.name))
        pings += s.pings_read
    return time.perf_counter() - t0, pings


def _npz(folder: Path) -> Path:
    folder.mkdir(parents=True)
    return folder / "canonical.npz"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--files", type=int, default=16)
    ap.add_argument("--pings", type=int, default=5000, help="pings per file")
    ap.add_argument("--samples", type=int, default=1024, help="samples per side")
    ap.add_argument("--lines", type=int, default=2, help="distinct simulated lines")
    ap.add_argument("--repeat", type=int, default=2, help="rounds (medians reported)")
    ap.add_argument("--workdir", type=Path, default=Path(tempfile.gettempdir()))
    args = ap.parse_args()

    from sss_canonical_ros.io.parameter_file import load_parameter_file

    work = Path(tempfile.mkdtemp(prefix="bench_batch_", dir=args.workdir))
    try:
        t = time.perf_counter()
        sim = _simulate(work / "sim", args.lines, args.pings, args.samples)
        files = _archive(sim, work / "archive", args.files, args.lines)
        params = load_parameter_file(sim / "params.yaml")
        size = sum(f.stat().st_size for f in (work / "archive").rglob("*") if f.is_file())
        print(f"archive: {args.files} bags of {args.pings} pings, 2 x {args.samples} mono16 "
              f"(copies of {args.lines} simulated lines), {size / 1e6:.0f} MB, made in "
              f"{time.perf_counter() - t:.0f} s")
        runs: dict[str, list[tuple[float, ...]]] = {"1": [], "2": [], "seq": []}
        loads: dict[str, list[float]] = {k: [] for k in runs}
        for r in range(args.repeat):
            for workers in (1, 2):
                out = work / f"out{workers}_{r}"
                runs[str(workers)].append(_batch(work / "archive", out, params, workers))
                loads[str(workers)].append(os.getloadavg()[0])
                shutil.rmtree(out)
            out = work / f"seq_{r}"
            runs["seq"].append(_sequential(files, out, params))
            loads["seq"].append(os.getloadavg()[0])
            shutil.rmtree(out)
        med = {k: [statistics.median(c) for c in zip(*v, strict=True)] for k, v in runs.items()}
        seq_s, seq_pings = med["seq"]
        one_rate = med["1"][2] / med["1"][1]
        print()
        print(f"| run (median of {args.repeat}) | files | pings | total s | tasks s "
              "| pings/s (tasks) | vs 1 worker | load (1 min) |")
        print("|---|---|---|---|---|---|---|---|")
        print(f"| replay one file after another, no Dask | {args.files} | {seq_pings:.0f} | "
              f"{seq_s:.1f} | {seq_s:.1f} | {seq_pings / seq_s:.0f} | "
              f"{(seq_pings / seq_s) / one_rate:.2f}x | {statistics.median(loads['seq']):.1f} |")
        for workers in ("1", "2"):
            total, tasks, pings = med[workers]
            rate = pings / tasks
            print(f"| batch --workers {workers} | {args.files} | {pings:.0f} | {total:.1f} | "
                  f"{tasks:.1f} | {rate:.0f} | {rate / one_rate:.2f}x | "
                  f"{statistics.median(loads[workers]):.1f} |")
        per_round = [(b[2] / b[1]) / (a[2] / a[1])
                     for a, b in zip(runs["1"], runs["2"], strict=True)]
        print(f"\n2 workers / 1 worker, per round: {', '.join(f'{x:.2f}x' for x in per_round)}")
        print(f"{os.cpu_count()} cores; load average now {os.getloadavg()[0]:.2f}")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
