"""--overwrite replaces only outputs the package wrote, at every output of every command.

For each output option: a file of the user's at that path (or, for a folder of outputs, a file
of the user's under the output's name) is refused with the reason, one line, exit 1, and left
byte for byte as it was; the package's own output at that path is replaced. The package knows
its own by what it writes into each (sss_canonical_ros.files: a PNG's Software chunk, an NPZ's
arrays, a JSON document's keys, a CSV's columns, a GeoTIFF's SOFTWARE tag, the parameter
file's first line). The bag folders, replay's NPZ and PNG and the demo's folder: test_overwrite.
"""

from __future__ import annotations

import numpy as np
import pytest

from sss_canonical_ros.commands.main import main
from sss_canonical_ros.evaluation.pairs import PatchPair, save_pair

MINE = b"the user's own file\n"


@pytest.fixture(scope="module")
def pairs_dir(tmp_path_factory):
    """A folder of two patch pairs, as evaluate reads them."""
    folder = tmp_path_factory.mktemp("pairs")
    rng = np.random.default_rng(3)
    kp = np.array([[10.0, 10.0], [20.0, 30.0], [30.0, 15.0]])
    for name in ("a", "b"):
        image = rng.gamma(2.0, 1.0, (48, 48))
        save_pair(folder / f"{name}.npz", PatchPair(image, image * 1.1, kp, kp))
    return folder


def _cases(xtf, pairs, tmp):
    """``(command line, the output it writes)`` for every file output of every command."""
    csv = tmp / "points.csv"
    csv.write_text("ping,column\n10,100.5\n")
    x = str(xtf)
    return {
        "replay --png-raw": (["replay", x, "-o", str(tmp / "b1"), "--png-raw", str(tmp / "r.png")],
                             tmp / "r.png"),
        "replay --figure": (["replay", x, "-o", str(tmp / "b2"), "--figure", str(tmp / "f.png")],
                            tmp / "f.png"),
        "import-xtf params": (["import-xtf", x, "-o", str(tmp / "imp")],
                              tmp / "imp.params.yaml"),
        "evenness --json": (["evenness", x, "--json", str(tmp / "e.json")], tmp / "e.json"),
        "evenness --png": (["evenness", x, "--png", str(tmp / "e.png")], tmp / "e.png"),
        "sonar-altitude --csv": (["sonar-altitude", x, "--csv", str(tmp / "a.csv")],
                                 tmp / "a.csv"),
        "sonar-altitude --json": (["sonar-altitude", x, "--json", str(tmp / "a.json")],
                                  tmp / "a.json"),
        "sonar-altitude --png": (["sonar-altitude", x, "--png", str(tmp / "a.png")],
                                 tmp / "a.png"),
        "map-keypoints --output": (["map-keypoints", x, "--input", str(csv), "--output",
                                    str(tmp / "m.csv"), "--to", "canonical"], tmp / "m.csv"),
        "evaluate --json": (["evaluate", str(pairs), "--no-descriptors", "--json",
                             str(tmp / "s.json")], tmp / "s.json"),
        "figures": (["figures", x, "-o", str(tmp), "--max-pings", "60"],
                    tmp / "fig5_scotsman-iver2.png"),
        "mosaic -o": (["mosaic", x, "-o", str(tmp / "m.tif"), "--resolution", "1"],
                      tmp / "m.tif"),
        "mosaic --png": (["mosaic", x, "-o", str(tmp / "m2.tif"), "--resolution", "1", "--png",
                          str(tmp / "m2.png")], tmp / "m2.png"),
    }


CASES = ("replay --png-raw", "replay --figure", "import-xtf params", "evenness --json",
         "evenness --png", "sonar-altitude --csv", "sonar-altitude --json",
         "sonar-altitude --png", "map-keypoints --output", "evaluate --json", "figures",
         "mosaic -o", "mosaic --png")


@pytest.mark.parametrize("case", CASES)
def test_a_users_file_at_an_output_survives_overwrite(case, xtf_path, pairs_dir, tmp_path,
                                                      capsys):
    argv, output = _cases(xtf_path, pairs_dir, tmp_path)[case]
    output.write_bytes(MINE)
    assert main([*argv, "-q"]) == 1  # without --overwrite: refused
    assert "exists; refusing to overwrite it" in capsys.readouterr().err
    assert main([*argv, "--overwrite", "-q"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "this package wrote" in err[0] and str(output) in err[0], err
    assert output.read_bytes() == MINE


@pytest.mark.parametrize("case", CASES)
def test_the_packages_own_output_is_replaced(case, xtf_path, pairs_dir, tmp_path, capsys):
    argv, output = _cases(xtf_path, pairs_dir, tmp_path)[case]
    assert main([*argv, "-q"]) == 0
    first = output.stat().st_ino
    if case.startswith(("replay", "import-xtf", "mosaic --png")):  # the bag / GeoTIFF too
        assert main([*argv, "-q"]) == 1
        capsys.readouterr()
    assert main([*argv, "--overwrite", "-q"]) == 0, capsys.readouterr().err
    # A new file renamed into place (written whole), not the old one written over.
    assert output.stat().st_ino != first and output.stat().st_size > 0
    assert not list(tmp_path.glob(".*.partial"))  # written whole: no temporary file left


def test_pairs_replace_only_pair_files(xtf_path, tmp_path, capsys):
    out = tmp_path / "pairs"
    argv = ["pairs", str(xtf_path), str(xtf_path), "-o", str(out), "--size", "8", "-q"]
    assert main(argv) == 0
    names = sorted(out.glob("*.npz"))
    assert names
    assert main([*argv, "--overwrite"]) == 0  # its own pair files are replaced
    names[0].write_bytes(MINE)
    assert main([*argv, "--overwrite"]) == 1
    err = capsys.readouterr().err
    assert "patch pair NPZ this package wrote" in err and names[0].read_bytes() == MINE


def test_simulate_replaces_only_its_own_files(tmp_path, capsys):
    out = tmp_path / "sim"
    argv = ["simulate", "-o", str(out), "--lines", "2", "--pings", "60", "--samples", "128",
            "--range", "12", "--altitudes", "3,4", "--blocks", "0", "--no-pairs", "-q"]
    assert main(argv) == 0
    assert main([*argv, "--overwrite"]) == 0  # its own survey is rewritten
    (out / "survey.yaml").write_bytes(MINE)
    assert main([*argv, "--overwrite"]) == 1
    assert "this package wrote" in capsys.readouterr().err
    assert (out / "survey.yaml").read_bytes() == MINE


@pytest.mark.slow
def test_batch_refuses_a_manifest_and_a_mosaic_it_did_not_write(xtf_path, tmp_path, capsys):
    out = tmp_path / "batch"
    out.mkdir()
    (out / "manifest.json").write_bytes(MINE)
    assert main(["batch", str(xtf_path), "-o", str(out), "--workers", "1", "-q"]) == 1
    assert "batch manifest this package wrote" in capsys.readouterr().err
    assert (out / "manifest.json").read_bytes() == MINE
    tif = tmp_path / "mine.tif"
    tif.write_bytes(MINE)
    assert main(["batch", str(xtf_path), "-o", str(tmp_path / "b2"), "--workers", "1", "-q",
                 "--mosaic", str(tif), "--resolution", "1", "--overwrite"]) == 1
    assert "GeoTIFF this package wrote" in capsys.readouterr().err
    assert tif.read_bytes() == MINE
