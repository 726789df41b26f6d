"""One chunking for every reader (core/chunks.py): pings gathered by width, sample type and
slant resolution, at most CHUNK at a time, refused as oversized_grid when they would fix a grid
too large; the replayer (replay.writer), the readers of canonical rows (io.canonical, used by
mosaic and pairs) and evenness cut the very same chunks."""

from __future__ import annotations

import itertools
from typing import NamedTuple

import numpy as np
from bagfactory import image_msg, make_synthetic, survey_messages, write_bag
from hypothesis import given, settings
from hypothesis import strategies as st

from sss_canonical_ros.core.chunks import Chunker
from sss_canonical_ros.core.enums import PingStatus
from sss_canonical_ros.core.pipeline import PingPipeline
from sss_canonical_ros.errors import GridError
from sss_canonical_ros.io.canonical import StreamCounts, canonical_chunks
from sss_canonical_ros.io.survey import SurveySource
from sss_canonical_ros.replay import replay


class Ping(NamedTuple):
    row: np.ndarray
    altitude: float
    roll_deg: float
    slant_resolution: float | None


_KINDS = [(200, np.uint8, 0.05), (200, np.uint16, 0.05), (160, np.uint8, 0.05),
          (200, np.uint8, 0.04)]


@settings(max_examples=40, deadline=None)
@given(kinds=st.lists(st.sampled_from(range(len(_KINDS))), min_size=1, max_size=14),
       rolled=st.lists(st.booleans(), min_size=14, max_size=14),
       size=st.integers(1, 5), seed=st.integers(0, 2**16))
def test_chunks_cut_at_every_change_and_at_the_size_and_transform_as_pings_one_by_one(
        kinds, rolled, size, seed):
    rng = np.random.default_rng(seed)
    pings = []
    for i, k in enumerate(kinds):
        n, dtype, dr = _KINDS[k]
        row = rng.integers(1, 200, 2 * n).astype(dtype)
        pings.append(Ping(row, float(rng.uniform(2.0, 4.0)), 3.0 * rolled[i], dr))
    pipe = PingPipeline({"slant_resolution": 0.05, "ground_resolution": 0.1,
                         "lambertian_law": "cos2"})
    chunker: Chunker[Ping] = Chunker(pipe, refused=lambda n, e: None, size=size)
    chunks = [c for p in pings for c in chunker.add(p)] + list(chunker.flush())
    # Reference: runs of one (width, dtype, slant resolution), each cut every `size` pings.
    want = []
    runs = itertools.groupby(pings, key=lambda p: (p.row.size, p.row.dtype, p.slant_resolution))
    for _, run in runs:
        run = list(run)
        want += [run[i:i + size] for i in range(0, len(run), size)]
    assert [c.pings for c in chunks] == want
    one_by_one = PingPipeline({"slant_resolution": 0.05, "ground_resolution": 0.1,
                               "lambertian_law": "cos2"})
    for c in chunks:
        np.testing.assert_array_equal(c.rows, np.stack([p.row for p in c.pings]))
        assert c.rows.dtype == c.pings[0].row.dtype
        np.testing.assert_array_equal(c.altitudes, [p.altitude for p in c.pings])
        level = not any(p.roll_deg for p in c.pings)
        assert (c.rolls is None) == level
        if not level:
            np.testing.assert_array_equal(c.rolls, [p.roll_deg for p in c.pings])
        got = chunker.canonicalize(c)
        alone = [one_by_one.canonicalize(p.row, np.array([p.altitude]), p.slant_resolution,
                                         p.roll_deg or None) for p in c.pings]
        np.testing.assert_array_equal(got, np.stack(alone))  # bit for bit
        assert c.grid == pipe.grid


def test_a_chunk_that_would_fix_an_oversized_grid_is_refused_and_the_grid_stays_free():
    pipe = PingPipeline({"slant_resolution": 0.05, "ground_resolution": 0.05})
    refusals: list[tuple[int, str]] = []

    def refused(n: int, e: GridError) -> None:
        refusals.append((n, str(e)))

    chunker: Chunker[Ping] = Chunker(pipe, refused, size=4)
    wide = [Ping(np.ones(2 * 2_000_000, np.uint8), 5.0, 0.0, 0.05)] * 3
    sane = [Ping(np.ones(800, np.uint8), 5.0, 0.0, 0.05)] * 2
    out = [c for p in wide + sane for c in chunker.add(p)] + list(chunker.flush())
    assert len(refusals) == 1 and refusals[0][0] == 3
    assert "2000000 bins per side" in refusals[0][1]
    assert [len(c.pings) for c in out] == [2] and out[0].grid.n_bins == 400


def test_the_replay_and_the_canonical_reader_cut_the_same_chunks(tmp_path):
    # Pings of two widths (the narrow ones are cut to the grid the first sane ping fixed) and
    # a wide one that would fix an oversized grid.
    s = make_synthetic(n_pings=40, n=400)
    rows = (s.values * 200).astype(np.uint8)
    msgs = [image_msg(r, t, "mono8", False) for r, t in zip(rows, s.ping_stamps, strict=True)]
    msgs[2] = image_msg(np.full(2 * 2_000_000, 7, np.uint8), int(s.ping_stamps[2]), "mono8",
                        False)
    for i in (20, 21, 22):
        msgs[i] = image_msg(rows[i][100:700], int(s.ping_stamps[i]), "mono8", False)
    bag = write_bag(tmp_path / "in", survey_messages(s, msgs, "sensor_msgs/msg/Image"))
    params = {"slant_resolution": 0.05, "ground_resolution": 0.05}
    summary = replay(SurveySource(bag, params), tmp_path / "out", npz=tmp_path / "c.npz")
    counts = StreamCounts()
    chunks = list(canonical_chunks(SurveySource(bag, params), counts=counts))
    assert summary.skipped[PingStatus.OVERSIZED_GRID] == 1
    assert counts.skipped == {k: v for k, v in summary.skipped.items() if v}
    assert counts.pings_transformed == summary.pings_written == 40 - sum(summary.skipped.values())
    z = np.load(tmp_path / "c.npz")
    np.testing.assert_array_equal(np.concatenate([c.canonical for c in chunks]), z["canonical"])
    np.testing.assert_array_equal([p.stamp_ns for c in chunks for p in c.pings], z["stamps_ns"])
    # Cut at the width changes only: before, at and after the three narrow pings.
    assert [c.raw.shape[1] for c in chunks] == [800, 600, 800]
