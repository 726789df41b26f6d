"""``sss-canonical mosaic`` end to end: lines in three headings, the real XTF, bad input."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import yaml

from sss_canonical_ros.commands.main import main
from sss_canonical_ros.io.canonical import canonical_chunks
from sss_canonical_ros.mosaic.crs import Reprojection
from sss_canonical_ros.sim.crossing import (
    crossing_parameters,
    simulate_crossing,
    write_crossing_bags,
)
from sss_canonical_ros.sim.options import SurveyOptions

rasterio = pytest.importorskip("rasterio")

TINY = SurveyOptions(lines=3, pings=200, samples=256, slant_range=12.0, altitudes=(3.0, 3.5, 4.0),
                     blocks=0, seed=7, ping_spacing=0.1, map_resolution=0.05,
                     ground_resolution=0.05)


@pytest.fixture(scope="module")
def crossing(tmp_path_factory):
    """Three lines at 0, 60 and 120 degrees over one world map, as bags with /odom."""
    folder = tmp_path_factory.mktemp("crossing")
    survey = simulate_crossing(TINY)
    bags = write_crossing_bags(survey, folder / "bags")
    params = folder / "params.yaml"
    params.write_text(yaml.safe_dump({"sss_canonical": {"ros__parameters":
                                                        crossing_parameters(survey)}}))
    return survey, bags, params


def read(tif):
    with rasterio.open(tif) as src:
        return src.read(1), src.bounds, src.res[0], src.crs, src


def test_mosaic_of_three_headings_matches_the_world_map(crossing, tmp_path, capsys):
    survey, bags, params = crossing
    out = tmp_path / "m.tif"
    assert main(["mosaic", *map(str, bags), "-o", str(out), "--resolution", "0.2",
                 "--params", str(params), "--png", str(tmp_path / "m.png")]) == 0
    text = capsys.readouterr().out
    assert "CRS EPSG:32633" in text and text.count("200 placed (200 with a pose)") == 3
    img, (west, south, east, north), res, crs, _ = read(out)
    assert crs.to_epsg() == 32633 and res == 0.2
    truth = survey.world.mean_over(west, north, res, img.shape)
    ok = np.isfinite(img)
    assert ok.mean() > 0.5
    assert np.corrcoef(img[ok], truth[ok])[0, 1] > 0.8
    # the footprint is the three swaths: nothing beyond any line's reach
    e = west + (np.arange(img.shape[1]) + 0.5) * res
    n = north - (np.arange(img.shape[0]) + 0.5) * res
    ee, nn = np.meshgrid(e, n)
    inside = np.zeros(img.shape, bool)
    for line in survey.lines:
        psi = math.radians(line.heading_deg[0])
        de, dn = ee - line.east[0], nn - line.north[0]
        along = de * math.sin(psi) + dn * math.cos(psi)
        across = de * math.cos(psi) - dn * math.sin(psi)
        inside |= ((along > -res) & (along < (len(line.east) - 1) * 0.1 + res)
                   & (np.abs(across) < TINY.slant_range + res))
    assert not ok[~inside].any()
    assert (tmp_path / "m.png").stat().st_size > 10_000


def test_nearest_blend_and_bounded_memory_give_a_mosaic_too(crossing, tmp_path):
    survey, bags, params = crossing
    a, b = tmp_path / "a.tif", tmp_path / "b.tif"
    assert main(["mosaic", *map(str, bags), "-o", str(a), "--resolution", "0.2", "-q",
                 "--params", str(params), "--blend", "nearest"]) == 0
    assert main(["mosaic", *map(str, bags), "-o", str(b), "--resolution", "0.2", "-q",
                 "--params", str(params), "--blend", "nearest", "--max-memory", "0.5"]) == 0
    ia, ib = read(a)[0], read(b)[0]
    np.testing.assert_array_equal(ia, ib)  # spooling tiles to disk changes nothing
    assert not list(tmp_path.glob("*.spool"))  # and leaves no spool behind


def test_inputs_in_different_crss_are_refused_unless_crs_says(crossing, tmp_path, capsys):
    survey, bags, params = crossing
    # line 1 again, its poses in the next UTM zone (positions and grid headings reprojected)
    to34 = Reprojection("EPSG:32633", "EPSG:32634")
    line = survey.lines[1]
    e, n, h = to34(line.east, line.north, line.heading_deg)
    moved = replace(survey, lines=(replace(line, east=e, north=n, heading_deg=h),))
    other = write_crossing_bags(moved, tmp_path / "utm34", crs="EPSG:32634")[0]
    out = tmp_path / "m.tif"
    assert main(["mosaic", str(bags[0]), str(other), "-o", str(out), "--resolution", "0.25",
                 "--params", str(params)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "different CRSs" in err and "EPSG:32634" in err
    assert "--crs" in err and not out.exists()
    assert main(["mosaic", str(bags[0]), str(other), "-o", str(out), "--resolution", "0.25",
                 "--params", str(params), "--crs", "EPSG:32633", "-q"]) == 0
    same = tmp_path / "same.tif"
    assert main(["mosaic", str(bags[0]), str(bags[1]), "-o", str(same), "--resolution",
                 "0.25", "--params", str(params), "-q"]) == 0
    a, b = read(out)[0], read(same)[0]
    assert a.shape == b.shape
    both = np.isfinite(a) & np.isfinite(b)
    assert both.sum() > 0.99 * np.isfinite(b).sum()
    assert np.nanmean(np.abs(a[both] - b[both])) < 0.02 * np.nanmean(b[both])


def test_bad_input_gets_one_line(crossing, tmp_path, capsys):
    survey, bags, params = crossing
    cases = [
        ([str(bags[0]), "-o", str(tmp_path / "m.tif"), "--resolution", "0.5"],
         "no pose source"),  # without the parameters: no pose topic
        ([str(bags[0]), "-o", str(tmp_path / "no" / "m.tif"), "--resolution", "0.5",
          "--params", str(params)], "does not exist"),
        ([str(bags[0]), "-o", str(tmp_path / "m.tif"), "--resolution", "-1",
          "--params", str(params)], "positive"),
        ([str(bags[0]), "-o", str(tmp_path / "m.tif"), "--resolution", "0.5",
          "--params", str(params), "--crs", "EPSG:nonsense"], "not a CRS"),
        ([str(bags[0]), "-o", str(tmp_path / "m.tif"), "--resolution", "0.5",
          "--params", str(params), "-p", "pose_topic:=/nothing"], "/nothing"),
    ]
    for argv, words in cases:
        assert main(["mosaic", *argv]) == 1, words
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and words in err, err
    existing = tmp_path / "exists.tif"
    existing.write_text("mine")
    assert main(["mosaic", str(bags[0]), "-o", str(existing), "--resolution", "0.5",
                 "--params", str(params)]) == 1
    assert "refusing to overwrite" in capsys.readouterr().err
    assert existing.read_text() == "mine"


def test_the_real_xtf_as_a_utm_mosaic_on_its_track(xtf_path, tmp_path, capsys):
    out = tmp_path / "xtf.tif"
    assert main(["mosaic", str(xtf_path), "-o", str(out), "--resolution", "0.25"]) == 0
    capsys.readouterr()
    img, (west, south, east, north), res, crs, _ = read(out)
    assert crs.to_string().startswith("EPSG:326")  # WGS 84 / UTM north
    chunks = list(canonical_chunks(xtf_path))
    reach = float(np.max(np.abs(chunks[0].grid.display_offsets)))
    x, y, h = (np.concatenate(v) for v in zip(*(b.positions for b in chunks), strict=True))
    ok = np.isfinite(img)
    e = west + (np.arange(img.shape[1]) + 0.5) * res
    n = north - (np.arange(img.shape[0]) + 0.5) * res
    ee, nn = np.meshgrid(e, n)
    pts = np.column_stack([ee[ok], nn[ok]])
    # each pixel with data: its nearest ping, and its offset across that ping's track
    best = np.full(len(pts), np.inf)
    across = np.zeros(len(pts))
    for i in range(0, len(x), 25):
        d = np.hypot(pts[:, 0, None] - x[None, i:i + 25], pts[:, 1, None] - y[None, i:i + 25])
        k = d.argmin(axis=1)
        closer = d[np.arange(len(pts)), k] < best
        best[closer] = d[np.arange(len(pts)), k][closer]
        psi = np.radians(h[i + k])
        a = (pts[:, 0] - x[i + k]) * np.cos(psi) - (pts[:, 1] - y[i + k]) * np.sin(psi)
        across[closer] = a[closer]
    assert best.max() < reach + 2 * res  # the footprint is the swath about the track
    far = np.abs(across) > 0.5 * reach
    assert (across[far] > 0).sum() > 1000 and (across[far] < 0).sum() > 1000  # both sides
    # the swath is filled: pixels near the track's middle, off the nadir, all have data
    mid = len(x) // 2
    psi = math.radians(h[mid])
    for o in np.linspace(-0.9 * reach, 0.9 * reach, 19):
        if abs(o) < 0.3 * reach:
            continue  # nadir gap
        pe, pn = x[mid] + o * math.cos(psi), y[mid] - o * math.sin(psi)
        r, c = int((north - pn) / res), int((pe - west) / res)
        assert np.isfinite(img[r, c]), o


def test_a_truncated_input_gives_one_line_and_no_broken_output(crossing, tmp_path, capsys):
    import os
    import shutil

    survey, bags, params = crossing
    cut = tmp_path / "cut"
    shutil.copytree(bags[1], cut)
    mcap = next(cut.glob("*.mcap"))
    os.truncate(mcap, int(mcap.stat().st_size * 0.6))  # inside the bag's only chunk
    out = tmp_path / "m.tif"
    assert main(["mosaic", str(bags[0]), str(cut), "-o", str(out), "--resolution", "0.25",
                 "--params", str(params), "-q"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(cut) in err and "truncated" in err
    # nothing of the cut bag could be read: no mosaic at all, and no partial file left
    assert not out.exists() and not list(tmp_path.glob("*.partial"))
