"""Pose association, REP 103 angles and the world position of canonical columns (core/pose.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sss_canonical_ros.core.pose import (
    NO_POSE,
    OK,
    STALE_POSE,
    Pose,
    PoseBuffer,
    PoseFrame,
    PoseLookup,
    angles_to_quaternion,
    column_world_positions,
    pitch_for_altitude,
    quaternion_to_angles,
)


def test_heading_interpolates_across_north():
    b = PoseBuffer(max_age=1.0)
    b.add(0.0, 0.0, 0.0, 350.0, 0.0, 0.0)
    b.add(1.0, 4.0, -2.0, 20.0, 2.0, -4.0)
    # 350 -> 20 is 30 degrees clockwise through north, not 330 back through south.
    mid = b.at(0.5).pose
    assert mid.heading_deg == pytest.approx(5.0)
    assert (mid.x, mid.y, mid.roll_deg, mid.pitch_deg) == pytest.approx((2.0, -1.0, 1.0, -2.0))
    assert b.at(0.25).pose.heading_deg == pytest.approx(357.5)
    assert b.at(1 / 3).pose.heading_deg == pytest.approx(0.0, abs=1e-9)
    # And back again: 20 -> 350 anticlockwise.
    b2 = PoseBuffer()
    b2.add(0.0, 0.0, 0.0, 20.0)
    b2.add(1.0, 0.0, 0.0, 350.0)
    assert b2.at(0.75).pose.heading_deg == pytest.approx(357.5)


def test_roll_interpolates_across_180():
    b = PoseBuffer()
    b.add(0.0, 0.0, 0.0, 0.0, 170.0, 0.0)
    b.add(1.0, 0.0, 0.0, 0.0, -170.0, 0.0)
    assert abs(b.at(0.5).pose.roll_deg) == pytest.approx(180.0)


def test_hold_stale_and_none():
    b = PoseBuffer(max_age=0.5)
    assert b.at(3.0).reason == NO_POSE
    b.add(10.0, 1.0, 2.0, 45.0, 1.0, 2.0)
    assert b.at(9.99).reason == NO_POSE  # never extrapolated backwards
    held = b.at(10.4)
    assert held.reason == OK and held.age == pytest.approx(0.4)
    assert (held.pose.x, held.pose.heading_deg) == (1.0, 45.0)
    stale = b.at(10.6)
    assert stale.reason == STALE_POSE and math.isnan(stale.pose.x)
    assert stale.age == pytest.approx(0.6)


def test_fix_without_orientation_keeps_position():
    b = PoseBuffer()
    b.add(0.0, 0.0, 0.0, 90.0, 2.0, 1.0)
    b.add(1.0, 10.0, 0.0, math.nan, math.nan, math.nan)
    p = b.at(0.5).pose
    assert p.x == 5.0 and math.isnan(p.heading_deg) and not p.has_attitude


def test_refuses_a_fix_without_position():
    with pytest.raises(ValueError, match="finite"):
        PoseBuffer().add(0.0, math.nan, 0.0, 0.0)


def test_a_fix_from_the_future_is_refused_and_counted():
    b = PoseBuffer(max_age=1.0)
    assert b.add(10.0, 1.0, 0.0, 0.0, now=10.0)
    assert not b.add(1e9, 5.0, 0.0, 0.0, now=10.5)  # a broken clock, not a fix
    assert b.refused == 1 and len(b) == 1 and b.at(10.5).pose.x == 1.0


def test_late_samples_are_sorted_in():
    b = PoseBuffer()
    b.add(2.0, 2.0, 0.0, 0.0)
    b.add(0.0, 0.0, 0.0, 0.0)
    assert b.at(1.0).pose.x == pytest.approx(1.0)


@given(st.floats(0, 360, exclude_max=True), st.floats(-179, 179), st.floats(0, 1))
def test_interpolated_heading_stays_on_the_shorter_arc(h0, turn, w):
    b = PoseBuffer()
    b.add(0.0, 0.0, 0.0, h0)
    b.add(1.0, 0.0, 0.0, (h0 + turn) % 360.0)
    h = b.at(w).pose.heading_deg
    assert 0.0 <= h < 360.0
    # The heading turned so far is w of the turn, on the circle.
    done = (h - h0 + 180.0) % 360.0 - 180.0
    assert done == pytest.approx(w * turn, abs=1e-6)


# -- quaternions (hand-worked) ---------------------------------------------------------------

S45 = math.sqrt(0.5)


@pytest.mark.parametrize(
    ("heading", "roll", "pitch", "quaternion"),
    [
        (90.0, 0.0, 0.0, (0.0, 0.0, 0.0, 1.0)),  # east: yaw 0, the identity
        (0.0, 0.0, 0.0, (0.0, 0.0, S45, S45)),  # north: yaw +90 about up
        (180.0, 0.0, 0.0, (0.0, 0.0, -S45, S45)),  # south: yaw -90
        (90.0, 10.0, 0.0, (math.sin(math.radians(5)), 0.0, 0.0, math.cos(math.radians(5)))),
        (90.0, 0.0, 20.0, (0.0, math.sin(math.radians(10)), 0.0, math.cos(math.radians(10)))),
        # north and rolled 90: Rz(90) Rx(90) = (0.5, 0.5, 0.5, 0.5)
        (0.0, 90.0, 0.0, (0.5, 0.5, 0.5, 0.5)),
    ],
)
def test_quaternion_hand_worked(heading, roll, pitch, quaternion):
    q = angles_to_quaternion(heading, roll, pitch)
    assert np.allclose(q, quaternion, atol=1e-12)
    back = quaternion_to_angles(*quaternion)
    assert np.allclose(back, (heading, roll, pitch), atol=1e-9)


def _rotate(q, v):
    """v rotated by the unit quaternion q = (x, y, z, w), written out (no library)."""
    x, y, z, w = q
    r = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    return r @ np.asarray(v, dtype=float)


def test_rep103_signs_mean_what_they_say():
    # Positive roll lowers starboard: the body's starboard axis (0, -1, 0) points below level.
    starboard = _rotate(angles_to_quaternion(30.0, 10.0, 0.0), (0.0, -1.0, 0.0))
    assert starboard[2] == pytest.approx(-math.sin(math.radians(10.0)))
    # Positive pitch lowers the bow.
    bow = _rotate(angles_to_quaternion(30.0, 0.0, 5.0), (1.0, 0.0, 0.0))
    assert bow[2] == pytest.approx(-math.sin(math.radians(5.0)))
    # Heading 30 (clockwise from north): the bow points at east sin 30, north cos 30.
    bow = _rotate(angles_to_quaternion(30.0), (1.0, 0.0, 0.0))
    assert bow[:2] == pytest.approx((0.5, math.cos(math.radians(30.0))))


@given(st.floats(0, 359.9), st.floats(-89, 89), st.floats(-80, 80))
def test_quaternion_round_trip(heading, roll, pitch):
    back = quaternion_to_angles(*angles_to_quaternion(heading, roll, pitch))
    dh = (float(back[0]) - heading + 180.0) % 360.0 - 180.0
    assert abs(dh) < 1e-6
    assert float(back[1]) == pytest.approx(roll, abs=1e-6)
    assert float(back[2]) == pytest.approx(pitch, abs=1e-6)


def test_zero_quaternion_has_no_angles():
    assert all(math.isnan(float(a)) for a in quaternion_to_angles(0.0, 0.0, 0.0, 0.0))


# -- world positions -------------------------------------------------------------------------


def test_columns_lie_to_starboard_of_the_heading():
    offsets = np.array([-10.0, -1.0, 1.0, 10.0])  # port negative
    e, n = column_world_positions(0.0, 0.0, 90.0, offsets)  # heading east: starboard is south
    assert np.allclose(e, 0.0) and np.allclose(n, [10.0, 1.0, -1.0, -10.0])
    e, n = column_world_positions(5.0, 5.0, 225.0, offsets)  # south-west: starboard north-west
    assert np.allclose(e, 5.0 - offsets * S45) and np.allclose(n, 5.0 + offsets * S45)


def test_columns_per_ping_broadcast_and_nan():
    offsets = np.array([-1.0, 1.0])
    e, n = column_world_positions(np.array([0.0, np.nan]), np.array([0.0, 1.0]),
                                  np.array([0.0, 0.0]), offsets)
    assert e.shape == (2, 2) and np.allclose(e[0], [-1.0, 1.0]) and np.isnan(e[1]).all()


# -- the pipeline's pose rules, one place for the node and the survey (docs/spec.md 6.1) -------


@given(st.lists(st.sampled_from(["", "map", "odom", "EPSG:32633"]), max_size=30))
def test_the_first_pose_with_a_frame_fixes_it_and_others_are_ignored(frames):
    frame = PoseFrame()
    admitted = [frame.admit(f) for f in frames]
    first = next((f for f in frames if f), "")
    # Reference: until a frame is known every sample is admitted (and the first with a frame
    # fixes it); after that only samples in that frame are.
    want, fixed = [], ""
    for f in frames:
        want.append(not fixed or f == fixed)
        fixed = fixed or f
    assert admitted == want and frame.frame == first
    frame.clear()
    assert frame.frame == "" and frame.admit("odom") and frame.frame == "odom"


def test_the_sonar_altitude_takes_the_pose_pitch_else_the_recorded_else_level():
    tilted = PoseLookup(Pose(1.0, 2.0, 90.0, 4.0, -3.0), OK, 0.0)
    no_attitude = PoseLookup(Pose(1.0, 2.0, 90.0), OK, 0.0)
    stale = PoseLookup(Pose(math.nan, math.nan, math.nan, math.nan, 7.0), STALE_POSE, 2.0)
    assert pitch_for_altitude(tilted, 5.0) == -3.0
    assert pitch_for_altitude(no_attitude, 5.0) == 5.0
    assert pitch_for_altitude(stale, 5.0) == 5.0  # a pose without position is no pose
    assert pitch_for_altitude(None, 5.0) == 5.0
    assert pitch_for_altitude(None) == 0.0 and pitch_for_altitude(None, math.nan) == 0.0
