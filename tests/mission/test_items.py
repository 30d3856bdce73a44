"""Typed mission items and their one conversion to and from MISSION_ITEM_INT."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink

from mission.items import (
    FRAME_GLOBAL,
    FRAME_MISSION,
    ChangeSpeed,
    GimbalNeutral,
    Land,
    MissionItem,
    PointGimbalAt,
    RawItem,
    StartPhotos,
    StopPhotos,
    Takeoff,
    Waypoint,
    from_raw,
    same_mission,
    to_raw,
)

lat = st.integers(-900_000_000, 900_000_000).map(lambda k: k / 1e7)
lon = st.integers(-1_800_000_000, 1_800_000_000).map(lambda k: k / 1e7)
alt = st.floats(-400, 9000, allow_nan=False)
seconds = st.floats(0, 3600, allow_nan=False)
items: st.SearchStrategy[MissionItem] = st.one_of(
    st.builds(Takeoff, lat, lon, alt),
    st.builds(ChangeSpeed, st.floats(0.5, 40)),
    st.builds(Waypoint, lat, lon, alt, seconds, st.floats(0.5, 20)),
    st.builds(PointGimbalAt, lat, lon, alt),
    st.just(GimbalNeutral()),
    st.builds(StartPhotos, st.floats(0.5, 10)),
    st.just(StopPhotos()),
    st.builds(Land, lat, lon, alt, st.booleans()),
)


@given(st.lists(items, min_size=1, max_size=12))
def test_items_survive_the_trip_through_mission_item_int(mission: list[MissionItem]) -> None:
    """from_raw(to_raw(items)) gives back the very items: the conversion loses nothing."""
    raw = to_raw(mission)
    assert [from_raw(r) for r in raw] == mission


@given(st.lists(items, min_size=1, max_size=12))
def test_raw_items_are_numbered_and_framed(mission: list[MissionItem]) -> None:
    """Items are numbered from 0, only the first is current, positions are AMSL (MAV_FRAME_GLOBAL)."""
    raw = to_raw(mission)
    assert [r.seq for r in raw] == list(range(len(mission)))
    assert [r.current for r in raw] == [1] + [0] * (len(mission) - 1)
    for item, r in zip(mission, raw, strict=True):
        positional = isinstance(item, Takeoff | Waypoint | Land | PointGimbalAt)
        assert r.frame == (FRAME_GLOBAL if positional else FRAME_MISSION)


def test_commands_are_the_px4_ones() -> None:
    """Each record becomes the MAVLink command PX4 executes for it, photos as IMAGE_START/STOP_CAPTURE."""
    raw = to_raw([Takeoff(1, 2, 3), StartPhotos(2), StopPhotos(), Land(1, 2, 0, True)])
    assert [r.command for r in raw] == [
        mavlink.MAV_CMD_NAV_TAKEOFF,
        mavlink.MAV_CMD_IMAGE_START_CAPTURE,
        mavlink.MAV_CMD_IMAGE_STOP_CAPTURE,
        mavlink.MAV_CMD_NAV_LAND,
    ]
    assert raw[1].param2 == 2.0 and raw[3].param2 == 2.0  # interval; PX4 precision landing "required"


def test_an_unknown_command_is_rejected_by_name() -> None:
    """A MISSION_ITEM_INT towerpatrol never writes is an error naming its seq and command."""
    raw = RawItem(4, FRAME_MISSION, 183, 0, 1, 0, 0, 0, 0, 0, 0, 0)
    with pytest.raises(ValueError, match="item 4: MAVLink command 183"):
        from_raw(raw)


def test_same_mission_compares_as_float32_with_nan_equal() -> None:
    """A downloaded copy (float32 params, NaN yaw) is the same mission; a changed altitude is not."""
    a = to_raw([Waypoint(38.1, -3.1, 50.1, 360.0)])
    f32 = {f: float(np.float32(getattr(a[0], f))) for f in ("param1", "param2", "param3", "param4", "z")}
    b = [replace(a[0], **f32)]
    assert b[0].z != a[0].z
    moved = to_raw([Waypoint(38.1, -3.1, 51.0, 360.0)])
    assert same_mission(a, b)
    assert not same_mission(a, moved)
    assert not same_mission(a, a + a)


def test_a_download_in_the_int_frame_is_the_same_mission() -> None:
    """PX4 answers a download with MAV_FRAME_GLOBAL_INT where MAV_FRAME_GLOBAL was uploaded: the same
    mission, read back to the same items; a relative-altitude frame is a different mission."""
    sent = to_raw([Waypoint(38.1, -3.1, 50.1, 360.0)])
    back = [replace(sent[0], frame=mavlink.MAV_FRAME_GLOBAL_INT)]
    assert same_mission(sent, back)
    assert from_raw(back[0]) == from_raw(sent[0])
    relative = [replace(sent[0], frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)]
    assert not same_mission(sent, relative)
    with pytest.raises(ValueError, match="expected MAV_FRAME_GLOBAL"):
        from_raw(relative[0])
