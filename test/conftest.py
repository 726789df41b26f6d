"""Test set-up shared by every test: DDS on loopback in a random domain, and ../shared."""

from __future__ import annotations

import os
import random
from pathlib import Path

import pytest

# Before anything imports rclpy: keep discovery on loopback and away from other runs.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(1, 100)))
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")

PROJECT_ROOT = Path(__file__).resolve().parents[1]
SHARED = PROJECT_ROOT.parent / "shared"
XTF_PATH = SHARED / "data" / "xtf" / "scotsman-iver2.xtf"


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """``../shared``, or skip where it is absent."""
    if not SHARED.is_dir():
        pytest.skip(f"{SHARED} is absent")
    return SHARED


@pytest.fixture(scope="session")
def xtf_path() -> Path:
    """The real survey ``../shared/data/xtf/scotsman-iver2.xtf``, or skip where it is absent."""
    if not XTF_PATH.is_file():
        pytest.skip(f"{XTF_PATH} is absent")
    return XTF_PATH
