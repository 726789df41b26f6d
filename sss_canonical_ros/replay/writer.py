"""Chunks of ok pings through the core (here or in worker processes), in order, to the bag
and the spools."""

from __future__ import annotations

import json
import time
from collections import deque
from concurrent.futures import Future
from pathlib import Path

import numpy as np

from sss_canonical_ros.core.chunks import Chunker, PingChunk
from sss_canonical_ros.core.config import CanonicalConfig
from sss_canonical_ros.core.enums import PingStatus
from sss_canonical_ros.core.frames import pose_frame_id
from sss_canonical_ros.core.geometry import GroundGrid
from sss_canonical_ros.core.pipeline import PingPipeline
from sss_canonical_ros.core.pose import angles_to_quaternion
from sss_canonical_ros.core.transform import CanonicalTransform
from sss_canonical_ros.errors import GridError
from sss_canonical_ros.io.bags import BagWriter
from sss_canonical_ros.io.pings import canonical_image_fields, mono8_image_fields
from sss_canonical_ros.io.survey import SurveyPing
from sss_canonical_ros.render.waterfall import Waterfall
from sss_canonical_ros.replay.outputs import Columns, RowSpool
from sss_canonical_ros.replay.signals import worker_init
from sss_canonical_ros.replay.summary import (
    CANONICAL_POSE_TOPIC,
    CANONICAL_TOPIC,
    POSE_METADATA_KEY,
    WATERFALL_TOPIC,
    ReplaySummary,
)

__all__ = ["ChunkWriter"]

_WORKER_TRANSFORMS: dict[tuple, CanonicalTransform] = {}


def _transform_in_worker(config: CanonicalConfig, grid: GroundGrid, rows: np.ndarray,
                         alts: np.ndarray, rolls: np.ndarray | None = None) -> np.ndarray:
    """A chunk through the core in a worker process (one transform kept per config and grid)."""
    key = (config, grid)
    transform = _WORKER_TRANSFORMS.get(key)
    if transform is None:
        transform = _WORKER_TRANSFORMS[key] = CanonicalTransform(config, grid=grid)
    return transform(rows, alts, rolls)


class ChunkWriter:
    """Gathers ok pings into chunks (core.chunks), transforms each, writes the rows and feeds
    the other outputs."""

    def __init__(self, pipeline: PingPipeline, bag: BagWriter,
                 summary: ReplaySummary, waterfall: bool, spool_dir: dict[str, Path],
                 jobs: int = 1) -> None:
        self.pipeline, self.bag, self.summary = pipeline, bag, summary
        self._jobs = jobs
        self._pool = None
        if jobs > 1:
            import multiprocessing
            import os
            from concurrent.futures import ProcessPoolExecutor

            # Workers ignore the stop signals (this process drains them) and die with it.
            # Spawned, not forked: this process may run threads (the progress bar's monitor); a
            # fork can copy a lock one of them holds (Python 3.12 warns of it); a forkserver
            # would make the server, not this process, the workers' parent.
            self._pool = ProcessPoolExecutor(max_workers=jobs, initializer=worker_init,
                                             initargs=(os.getpid(),),
                                             mp_context=multiprocessing.get_context("spawn"))
        self._inflight: deque[tuple[PingChunk[SurveyPing], Future[np.ndarray]]] = deque()
        self._chunker: Chunker[SurveyPing] = Chunker(pipeline, self._refused)
        #: A chunk taken but not yet transformed (a KeyboardInterrupt in the core leaves it to
        #: finish()).
        self._untransformed: PingChunk[SurveyPing] | None = None
        self._want_waterfall = waterfall
        self._waterfall: Waterfall | None = None
        self._next_frame_ns = -(2**63)
        self._frame_version = 0
        self._spool_dir = spool_dir
        self.canonical: RowSpool | None = None
        self.raw: RowSpool | None = None
        #: Per-row values of the NPZ, an array per chunk (no Python list per ping).
        self.meta = Columns({"stamps_ns": np.int64, "log_times_ns": np.int64,
                             "altitudes": np.float64, "slant_resolution": np.float64,
                             "position": np.float64, "heading_deg": np.float64,
                             "roll_deg": np.float64, "pitch_deg": np.float64})
        #: The CRS or frame of the poses (set by the replay once the survey knows it), and
        #: whether they are an XTF's navigation (never a TF frame: core/frames.py).
        self.crs = ""
        self.from_navigation = False

    @property
    def pose_frame_id(self) -> str:
        """The TF frame the canonical poses are written in (docs/spec.md section 6.1)."""
        return pose_frame_id(self.crs, self.pipeline.parameters.world_frame,
                             from_navigation=self.from_navigation)

    @property
    def grid(self) -> GroundGrid | None:
        """The ground grid of the run, once the first chunk has fixed it."""
        return self.pipeline.grid

    def add(self, ping: SurveyPing) -> None:
        """One ok ping (in stream order); the chunks it completes are transformed."""
        for chunk in self._chunker.add(ping):
            self._transform(chunk)

    def flush(self) -> None:
        """Transform the pending pings as a chunk."""
        for chunk in self._chunker.flush():
            self._transform(chunk)

    def _refused(self, pings: int, error: GridError) -> None:
        # The first pings fix the grid; pings that would make it too large are refused and
        # counted, and the grid stays free for the next sane ones.
        self.summary.skipped[PingStatus.OVERSIZED_GRID] += pings
        self.summary.refusals.setdefault(PingStatus.OVERSIZED_GRID, str(error))

    def _transform(self, chunk: PingChunk[SurveyPing]) -> None:
        """Transform a chunk (here, or in a worker process with ``jobs`` > 1) and write it."""
        t0 = time.perf_counter()
        self._untransformed = chunk
        if self._pool is None:
            canonical = self._chunker.canonicalize(chunk)
            self._untransformed = None
            self.summary.seconds["transform"] += time.perf_counter() - t0
            self._write(chunk, canonical)
            return
        # Every worker uses the chunk's grid, the run's one.
        config = self.pipeline.config_for(chunk.slant_resolution)
        future = self._pool.submit(_transform_in_worker, config, chunk.grid, chunk.rows,
                                   chunk.altitudes, chunk.rolls)
        self._inflight.append((chunk, future))
        self._untransformed = None
        self.summary.seconds["transform"] += time.perf_counter() - t0
        while len(self._inflight) > self._jobs:
            self._collect()

    def _collect(self) -> None:
        """Wait for the oldest chunk in the workers and write it (chunks stay in order)."""
        chunk, future = self._inflight[0]
        t0 = time.perf_counter()
        canonical = future.result()
        self._inflight.popleft()
        self.summary.seconds["transform"] += time.perf_counter() - t0
        self._write(chunk, canonical)

    def _write(self, chunk: PingChunk[SurveyPing], canonical: np.ndarray) -> None:
        t0 = time.perf_counter()
        bag = self.bag
        written = 0
        try:
            for p, row in zip(chunk.pings, canonical, strict=True):
                bag.write_image(CANONICAL_TOPIC, p.log_time_ns, p.stamp_ns, p.frame_id,
                                canonical_image_fields(row))
                written += 1
                self.summary.pings_written += 1
                if p.has_pose:
                    self._write_pose(p)
                else:
                    self.summary.pings_without_pose += 1
                if self._want_waterfall:
                    self._waterfall_push(p, row)
        finally:
            # Only the rows the bag holds go to the NPZ and PNGs: the outputs agree even when
            # writing stops part-way (a full disk).
            if written:
                self._spool(chunk.pings[:written], chunk.rows[:written], canonical[:written],
                            chunk.slant_resolution)
        self.summary.seconds["write"] += time.perf_counter() - t0

    def _write_pose(self, p: SurveyPing) -> None:
        """The ping's pose on /sss/canonical_pose (docs/spec.md section 6.1), at its stamp."""
        q = tuple(float(v) for v in angles_to_quaternion(p.pose.heading_deg, p.pose.roll_deg,
                                                          p.pose.pitch_deg))
        self.bag.write_pose_stamped(CANONICAL_POSE_TOPIC, p.log_time_ns, p.stamp_ns,
                                    self.pose_frame_id, p.pose.x, p.pose.y, q)
        self.summary.poses_written += 1

    def _spool(self, pings: list[SurveyPing], rows: np.ndarray, canonical: np.ndarray,
               dr: float) -> None:
        if "canonical" in self._spool_dir:
            if self.canonical is None:
                self.canonical = RowSpool(self._spool_dir["canonical"], canonical.shape[1],
                                          np.dtype(np.float32))
            self.canonical.append(canonical)
            n = len(pings)
            poses = [p.pose for p in pings]
            self.meta.append(
                stamps_ns=np.fromiter((p.stamp_ns for p in pings), np.int64, n),
                log_times_ns=np.fromiter((p.log_time_ns for p in pings), np.int64, n),
                altitudes=np.fromiter((p.altitude for p in pings), np.float64, n),
                slant_resolution=np.full(n, dr),
                position=np.array([(q.x, q.y) for q in poses], np.float64).reshape(n, 2),
                heading_deg=np.fromiter((q.heading_deg for q in poses), np.float64, n),
                roll_deg=np.fromiter((q.roll_deg for q in poses), np.float64, n),
                pitch_deg=np.fromiter((q.pitch_deg for q in poses), np.float64, n),
            )
        if "raw" in self._spool_dir:
            if self.raw is None:
                self.raw = RowSpool(self._spool_dir["raw"], rows.shape[1], rows.dtype)
            if rows.shape[1] == self.raw.width:
                self.raw.append(rows)
            elif "raw pings of another width" not in " ".join(self.summary.notes):
                self.summary.notes.append(
                    f"--png-raw shows only the raw pings of width {self.raw.width} "
                    f"(raw pings of another width, {rows.shape[1]}, were left out)"
                )

    def _waterfall_push(self, ping: SurveyPing, row: np.ndarray) -> None:
        if self._waterfall is None:
            self._waterfall = Waterfall(self.pipeline.parameters.waterfall_height, row.shape[0])
        self._waterfall.push(row, tag=ping)
        if ping.log_time_ns >= self._next_frame_ns:
            self._write_frame()
            period_ns = int(1e9 / self.pipeline.parameters.waterfall_rate)
            self._next_frame_ns = ping.log_time_ns + period_ns

    def _write_frame(self) -> None:
        assert self._waterfall is not None  # a frame follows a push
        snap = self._waterfall.picture()
        p = snap.tag  # the newest ping: the frame carries its header and log time
        assert isinstance(p, SurveyPing)
        self.bag.write_image(WATERFALL_TOPIC, p.log_time_ns, p.stamp_ns, p.frame_id,
                             mono8_image_fields(snap.rows))
        self._frame_version = snap.version
        self.summary.waterfall_frames += 1

    def finish(self) -> None:
        """Transform the last chunk, then write the last waterfall frame, if it changed."""
        if self._untransformed is not None:
            self._transform(self._untransformed)
        self.flush()
        while self._inflight:
            self._collect()
        if self._waterfall is not None and self._waterfall.version != self._frame_version:
            self._write_frame()
        if self.crs:  # the CRS a frame id cannot hold goes into the bag's metadata
            self.bag.set_custom_data(POSE_METADATA_KEY, json.dumps(
                {"crs": self.crs, "frame_id": self.pose_frame_id}, sort_keys=True))

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
        for spool in (self.canonical, self.raw):
            if spool is not None:
                spool.close()
