"""Figures drawn with matplotlib: the right axes, labels, extents and colour bars (read from the
returned Figure), PNGs of the right size, and matplotlib never imported where no figure is drawn.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from PIL import Image

from sss_canonical_ros.commands.main import main
from sss_canonical_ros.errors import SssCanonicalError
from sss_canonical_ros.render.plots import (
    DPI,
    PairPanel,
    Series,
    canonical_panel,
    line_figure,
    pair_figure,
    raw_panel,
    save_figure,
    shrink,
    waterfall_figure,
)


def _png_size(path):
    with Image.open(path) as im:
        return im.size


def _main_axes(fig):
    """The axes that are not colour bars."""
    return [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]


def test_line_figure_has_its_labels_legend_and_size(tmp_path):
    x = np.arange(10.0)
    fig = line_figure([Series("a", x, x), Series("b", x, x ** 0.5)], "title", "x (m)", "y (s)",
                      size=(6.0, 3.0), reference=1.0)
    (ax,) = fig.axes
    assert (ax.get_title(), ax.get_xlabel(), ax.get_ylabel()) == ("title", "x (m)", "y (s)")
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["a", "b"]
    path = save_figure(fig, tmp_path / "line.png")
    assert _png_size(path) == (6 * DPI, 3 * DPI)
    with pytest.raises(SssCanonicalError, match="refusing to overwrite"):
        save_figure(fig, path)
    save_figure(fig, path, overwrite=True)  # its own PNG: replaced
    mine = tmp_path / "mine.png"
    mine.write_bytes(b"the user's picture")
    with pytest.raises(SssCanonicalError, match="not a PNG this package wrote"):
        save_figure(fig, mine, overwrite=True)
    assert mine.read_bytes() == b"the user's picture"


def test_waterfall_figure_places_columns_in_metres_port_negative(tmp_path):
    rng = np.random.default_rng(0)
    raw = rng.uniform(0, 100, (120, 2 * 300))
    canonical = rng.uniform(0, 1, (120, 2 * 200))
    canonical[:, 180:220] = np.nan  # the nadir zone
    fig = waterfall_figure([raw_panel("raw", raw, 0.05, first_sample_range=1.0),
                            canonical_panel("canonical", canonical, 0.1)],
                           title="line 0", first_ping=40, panel_size=(4.0, 4.0))
    axes = _main_axes(fig)
    assert len(axes) == 2 and len(fig.axes) == 4  # one colour bar per panel
    raw_ax, can_ax = axes
    assert raw_ax.get_xlim() == pytest.approx((-(1.0 + 300 * 0.05), 1.0 + 300 * 0.05))
    assert can_ax.get_xlim() == pytest.approx((-20.0, 20.0))
    assert raw_ax.get_xlabel().startswith("slant range (m)")
    assert can_ax.get_xlabel().startswith("ground range (m)")
    assert raw_ax.get_ylabel() == can_ax.get_ylabel() == "ping"
    assert raw_ax.get_ylim() == pytest.approx((39.5, 159.5))  # pings 40..159, oldest at bottom
    # The raw panel is two halves around the first sample's slant range.
    assert [im.get_extent()[:2] for im in raw_ax.get_images()] == [
        pytest.approx([-16.0, -1.0]), pytest.approx([1.0, 16.0])]
    bars = [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    assert all("no data" in b.get_xlabel() for b in bars)
    assert fig._suptitle.get_text() == "line 0"
    assert _png_size(save_figure(fig, tmp_path / "w.png")) == (8 * DPI, 4 * DPI)


def test_pair_figure_draws_one_row_per_pair_and_its_matches():
    rng = np.random.default_rng(1)
    img = rng.uniform(0, 1, (40, 50))
    kps = np.array([[10.0, 10.0], [20.0, 30.0], [30.0, 40.0]])
    pairs = [PairPanel("raw", img, img, kps, kps, [(0, 0, True), (1, 2, False)]),
             PairPanel("cos2", img, img, kps, kps)]
    fig = pair_figure(pairs)
    assert len(fig.axes) == 4
    assert fig.axes[0].get_title() == "raw: patch 1" and fig.axes[3].get_title() == "cos2: patch 2"
    assert all(ax.get_xlabel() == "column (px)" for ax in fig.axes)
    lines = [a for a in fig.artists]
    assert len(lines) == 2
    assert {tuple(np.round(a.get_edgecolor(), 3)) for a in lines} == {
        (0.196, 0.804, 0.196, 1.0), (1.0, 0.0, 0.0, 1.0)}  # limegreen and red


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(1, 40), st.integers(1, 40)),
              elements=st.one_of(st.floats(-1e3, 1e3), st.just(np.nan))),
       st.integers(1, 12), st.integers(1, 12), st.integers(1, 9))
def test_shrink_is_the_nan_ignoring_block_mean_whatever_the_chunk(image, max_rows, max_cols,
                                                                  chunk):
    out = shrink(image, max_rows, max_cols, chunk=chunk)
    fy = max(1, -(-image.shape[0] // max_rows))
    fx = max(1, -(-image.shape[1] // max_cols))
    assert out.shape == (image.shape[0] // fy, image.shape[1] // fx)
    assert out.shape[0] <= max_rows and out.shape[1] <= max_cols
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            block = image[i * fy:(i + 1) * fy, j * fx:(j + 1) * fx]
            finite = block[np.isfinite(block)]
            if finite.size:
                assert out[i, j] == pytest.approx(finite.mean(), rel=1e-5, abs=1e-3)
            else:
                assert np.isnan(out[i, j])


def test_matplotlib_is_imported_only_when_a_figure_is_drawn():
    code = (
        "import sys\n"
        "from sss_canonical_ros.commands.main import COMMANDS, main\n"
        "import importlib\n"
        "for module, _ in COMMANDS.values(): importlib.import_module(module)\n"
        "import sss_canonical_ros.render.plots, sss_canonical_ros.evaluation.figures\n"
        "try:\n"
        "    main(['--help'])\n"
        "except SystemExit:\n"
        "    pass\n"
        "print('matplotlib' in sys.modules)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "False"


def test_evenness_and_altitude_pictures_are_labelled_figures(xtf_path, tmp_path):
    from sss_canonical_ros.evaluation.altitude import trace_altitude, trace_figure
    from sss_canonical_ros.evaluation.evenness import evenness_figure, measure_evenness

    report = measure_evenness(xtf_path)
    (ax,) = evenness_figure(report).axes
    assert ax.get_xlabel() == "incidence angle (deg)"
    assert "mean" in ax.get_ylabel()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert [s.split()[0] for s in labels] == list(report.cv)
    trace = trace_altitude(xtf_path)
    (ax,) = trace_figure(trace).axes
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("ping", "altitude (m)")
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["recorded", "sonar estimate"]
    assert len(ax.get_lines()[1].get_ydata()) == len(trace.estimate)
    # The commands write them.
    png = tmp_path / "even.png"
    assert main(["evenness", str(xtf_path), "--png", str(png), "-q"]) == 0
    assert _png_size(png) == (900, 420)
    png = tmp_path / "alt.png"
    assert main(["sonar-altitude", str(xtf_path), "--png", str(png), "-q"]) == 0
    assert _png_size(png) == (900, 380)


def test_fig5_has_three_slant_panels_and_a_ground_panel(xtf_path):
    from sss_canonical_ros.core.parameters import config_from_parameters, validate_parameters
    from sss_canonical_ros.evaluation.figures import read_rows, stage_figure

    rows, alts, dr = read_rows(xtf_path, count=100)
    config = config_from_parameters(validate_parameters({"slant_resolution": dr,
                                                         "lambertian_law": "cos2"}))  # Fig. 5
    fig = stage_figure(rows, alts, config, first_ping=0)
    axes = _main_axes(fig)
    assert [ax.get_title() for ax in axes] == ["raw", "beam corrected", "angle corrected (cos2)",
                                               "slant range corrected"]
    assert [ax.get_xlabel().split()[0] for ax in axes] == ["slant"] * 3 + ["ground"]
    assert axes[0].get_ylim() == pytest.approx((-0.5, 99.5))


def test_replay_figure_and_the_plain_png_side_by_side(xtf_path, tmp_path, capsys):
    fig_png, plain = tmp_path / "fig.png", tmp_path / "plain.png"
    assert main(["replay", str(xtf_path), "-o", str(tmp_path / "bag"), "--figure", str(fig_png),
                 "--png", str(plain)]) == 0
    # 461: the first ping, without a recorded altitude, takes the sonar's (the default).
    assert f"{fig_png} (figure of 461 pings)" in capsys.readouterr().out
    assert _png_size(fig_png) == (1000, 550)
    with Image.open(plain) as im:  # the plain-data picture: one row per ping, one column per bin
        assert im.mode == "L" and im.size[1] == 461
