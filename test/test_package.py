"""The ament_python package: manifest, layout, the core's independence from ROS, a colcon build."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent


def test_package_xml_is_format_3_ament_python():
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == "sss_canonical_ros"
    assert root.findtext("export/build_type") == "ament_python"
    maintainer = root.find("maintainer")
    assert maintainer is not None and "@" in maintainer.get("email", "")
    exec_deps = {e.text for e in root.findall("exec_depend")}
    assert {"rclpy", "sensor_msgs", "std_msgs", "diagnostic_msgs", "python3-numpy"} <= exec_deps
    assert {"launch", "launch_ros", "geometry_msgs", "nav_msgs"} <= exec_deps
    test_deps = {e.text for e in root.findall("test_depend")}
    assert {"python3-pytest", "python3-hypothesis"} <= test_deps


def test_layout_and_script_dirs():
    for path in ("setup.py", "setup.cfg", "resource/sss_canonical_ros", "config", "launch",
                 "test", "README.md", "sss_canonical_ros/core/__init__.py"):
        assert (ROOT / path).exists(), path
    cfg = (ROOT / "setup.cfg").read_text()
    assert "script_dir=$base/lib/sss_canonical_ros" in cfg
    assert "install_scripts=$base/lib/sss_canonical_ros" in cfg


def test_ros_stays_out_of_install_requires():
    text = (ROOT / "setup.py").read_text()
    requires = text.split("install_requires=")[1].split("]")[0]
    assert "ros" not in requires.lower() and "rclpy" not in requires


def test_core_imports_no_ros_package():
    code = (
        "import sys; import sss_canonical_ros.core, sss_canonical_ros.core.parameters, "
        "sss_canonical_ros.io.pings; "
        "bad = [m for m in sys.modules if m.split('.')[0] in "
        "('rclpy', 'sensor_msgs', 'std_msgs', 'diagnostic_msgs', 'rosbags', 'mcap')]; "
        "print(','.join(bad)); sys.exit(1 if bad else 0)"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, f"core pulled in: {p.stdout.strip()} {p.stderr[-300:]}"


def _copy_package(dest: Path) -> None:
    ignore = shutil.ignore_patterns(".venv", ".git", "build", "install", "log", "out",
                                    "*.egg-info", "__pycache__", ".pytest_cache", ".ruff_cache",
                                    ".hypothesis")
    shutil.copytree(ROOT, dest, ignore=ignore)


@pytest.mark.slow
def test_colcon_builds_the_package(tmp_path):
    colcon = VENV_BIN / "colcon"
    if not colcon.exists():
        pytest.skip("colcon is not installed in this environment")
    ws = tmp_path / "ws"
    _copy_package(ws / "src" / "sss_canonical_ros")
    env = {**os.environ, "PATH": f"{VENV_BIN}{os.pathsep}{os.environ.get('PATH', '')}"}
    listed = subprocess.run([str(colcon), "list"], cwd=ws, capture_output=True, text=True,
                            env=env, timeout=120)
    assert listed.returncode == 0, listed.stderr
    assert "sss_canonical_ros" in listed.stdout and "(ros.ament_python)" in listed.stdout
    built = subprocess.run([str(colcon), "build", "--event-handlers", "console_cohesion-"],
                           cwd=ws, capture_output=True, text=True, env=env, timeout=300)
    assert built.returncode == 0, built.stdout[-2000:] + built.stderr[-2000:]
    prefix = ws / "install" / "sss_canonical_ros"
    for script in ("sss_canonical_node", "sss-canonical"):
        assert (prefix / "lib" / "sss_canonical_ros" / script).is_file(), script
    share = prefix / "share" / "sss_canonical_ros"
    assert (share / "package.xml").is_file()
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages"
            / "sss_canonical_ros").is_file()
    assert list((share / "config").glob("*.yaml")), "config/*.yaml not installed"
    assert list((share / "launch").glob("*.py")), "launch/*.py not installed"
    site = next(prefix.glob("lib/python3*/site-packages"))
    assert (site / "sss_canonical_ros" / "py.typed").is_file(), "py.typed not installed"
    check = subprocess.run(
        [sys.executable, "-c", "import sss_canonical_ros.core as c; print(c.__file__)"],
        capture_output=True, text=True, timeout=60, cwd=tmp_path,
        env={**env, "PYTHONPATH": str(site)},
    )
    assert check.returncode == 0 and str(site) in check.stdout, check.stderr


@pytest.mark.slow
def test_the_wheel_ships_py_typed(tmp_path):
    """PEP 561: a pip-installed package carries its type hints (``py.typed``)."""
    src = tmp_path / "src"
    _copy_package(src)
    built = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation",
         "--disable-pip-version-check", "-w", str(tmp_path / "dist"), str(src)],
        capture_output=True, text=True, timeout=300)
    assert built.returncode == 0, built.stdout[-2000:] + built.stderr[-2000:]
    wheel = next((tmp_path / "dist").glob("sss_canonical_ros-*.whl"))
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
    assert "sss_canonical_ros/py.typed" in names
    assert "sss_canonical_ros/core/chunks.py" in names
