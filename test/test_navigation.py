"""Navigation sources: UTM, pose messages, the XTF's navigation records (io/navigation.py)."""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from sss_canonical_ros.core.pose import angles_to_quaternion
from sss_canonical_ros.errors import PingFormatError
from sss_canonical_ros.io.navigation import (
    ODOMETRY,
    POSE_STAMPED,
    UtmProjector,
    decode_pose,
    utm_epsg,
    xtf_pose,
)
from sss_canonical_ros.io.xtf import read_xtf

XTF = Path(__file__).parent / "data" / "xtf" / "scotsman-iver2.xtf"


def test_utm_known_point():
    # The CN Tower, Toronto: 43 38' 33.24" N, 79 23' 13.7" W is zone 17, 630084 E 4833438 N
    # (the worked example of the UTM article in most references).
    lat = 43 + 38 / 60 + 33.24 / 3600
    lon = -(79 + 23 / 60 + 13.7 / 3600)
    p = UtmProjector()
    e, n, _ = p(lon, lat)
    assert p.crs == "EPSG:32617"
    assert e == pytest.approx(630084, abs=1.0) and n == pytest.approx(4833438, abs=1.0)


def test_zone_of_first_fix_is_kept():
    p = UtmProjector()
    p(-69.0 + 2.9, 48.0)  # zone 19
    e, _, _ = p(-69.0 + 3.2, 48.0)  # zone 20 by longitude, still projected in 19
    assert p.crs == "EPSG:32619" and e > 700_000


def test_zone_exceptions():
    assert utm_epsg(5.0, 60.0) == 32632  # south-west Norway
    assert utm_epsg(15.0, 78.0) == 32633  # Svalbard
    assert utm_epsg(179.99, 10.0) == 32660 and utm_epsg(180.0, 10.0) == 32660
    with pytest.raises(ValueError):
        utm_epsg(500.0, 0.0)


def test_grid_heading_follows_grid_north():
    # Off the central meridian grid north and true north differ: a course due true north has
    # the grid heading of a northward step measured in the projected grid.
    p = UtmProjector()
    lon, lat = -68.5, 48.4
    e0, n0, grid = p(lon, lat, 0.0)
    e1, n1, _ = p(lon, lat + 1e-4)
    bearing = math.degrees(math.atan2(e1 - e0, n1 - n0)) % 360.0
    assert grid == pytest.approx(bearing, abs=1e-4)


def _header(sec, nanosec, frame):
    return SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=nanosec), frame_id=frame)


def _pose(x, y, q):
    return SimpleNamespace(position=SimpleNamespace(x=x, y=y, z=-3.0),
                           orientation=SimpleNamespace(x=q[0], y=q[1], z=q[2], w=q[3]))


def test_decode_odometry_and_pose_stamped():
    q = angles_to_quaternion(30.0, 4.0, -2.0)
    odom = SimpleNamespace(header=_header(12, 500_000_000, "map"),
                           pose=SimpleNamespace(pose=_pose(1.5, -2.5, q)))
    s = decode_pose(ODOMETRY, odom)
    assert (s.stamp, s.crs, s.x, s.y) == (12.5, "map", 1.5, -2.5)
    assert (s.heading_deg, s.roll_deg, s.pitch_deg) == pytest.approx((30.0, 4.0, -2.0))
    ps = SimpleNamespace(header=_header(0, 0, "odom"), pose=_pose(1.0, 2.0, (0, 0, 0, 0)))
    s = decode_pose(POSE_STAMPED, ps)
    assert s.stamp is None and s.crs == "odom" and math.isnan(s.heading_deg)
    with pytest.raises(PingFormatError, match="not a"):
        decode_pose(ODOMETRY, ps)  # a PoseStamped has no pose.pose
    with pytest.raises(PingFormatError, match="not finite"):
        decode_pose(POSE_STAMPED, SimpleNamespace(header=_header(1, 0, "m"),
                                                  pose=_pose(math.nan, 0.0, q)))


def _records():
    import pyxtf

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        packets = pyxtf.xtf_read_gen(str(XTF), types=[pyxtf.XTFHeaderType.sonar])
        header = next(packets)
        return header, list(packets)


def test_xtf_ping_pose_is_its_navigation_record():
    header, records = _records()
    assert header.NavUnits == 3  # longitude / latitude
    pings = list(read_xtf(XTF))
    assert len(pings) == len(records)
    projector = UtmProjector()
    poses = [xtf_pose(p, projector, p.stamp) for p in pings]
    # Ping 0 of this file carries no fix (every navigation field is 0).
    assert records[0].SensorXcoordinate == 0 and poses[0] is None
    from pyproj import Proj, Transformer

    to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32619", always_xy=True)
    proj = Proj("EPSG:32619")
    checked = 0
    for k in (1, 2, 100, 230, len(records) - 1):
        r, s = records[k], poses[k]
        assert s is not None and s.crs == "EPSG:32619"
        e, n = to_utm.transform(r.SensorXcoordinate, r.SensorYcoordinate)
        assert (s.x, s.y) == pytest.approx((e, n), abs=1e-6)
        gamma = proj.get_factors(r.SensorXcoordinate, r.SensorYcoordinate).meridian_convergence
        true_heading = (s.heading_deg + gamma) % 360.0
        assert true_heading == pytest.approx(r.SensorHeading, abs=1e-4)
        assert s.roll_deg == pytest.approx(r.SensorRoll)
        assert s.pitch_deg == pytest.approx(-r.SensorPitch)  # XTF nose up -> REP 103
        checked += 1
    assert checked == 5
    rolls = np.array([s.roll_deg for s in poses if s is not None])
    assert rolls.min() == pytest.approx(-2.4, abs=1e-5) and rolls.max() == pytest.approx(3.9)
