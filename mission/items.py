"""Mission items as typed records with unit-suffixed fields, and their one conversion to MISSION_ITEM_INT.

Every positional item uses MAV_FRAME_GLOBAL: altitudes are metres above mean sea level, so a waypoint
stays at the right height when the hangars and the towers stand at different elevations (a frame relative
to home would put a tower approach on a hill too low). `to_raw` / `from_raw` are the only places that know
MAVLink command numbers and parameter slots.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

FRAME_GLOBAL = mavlink.MAV_FRAME_GLOBAL
FRAME_MISSION = mavlink.MAV_FRAME_MISSION
# The *_INT frames are the same frames for MISSION_ITEM_INT, whose x and y are integers anyway; PX4
# answers a download with MAV_FRAME_GLOBAL_INT where MAV_FRAME_GLOBAL was uploaded.
_SAME_FRAME = {
    mavlink.MAV_FRAME_GLOBAL_INT: mavlink.MAV_FRAME_GLOBAL,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
}


def frame_kind(frame: int) -> int:
    """The frame with its *_INT twin folded onto it: what the altitudes and positions mean."""
    return _SAME_FRAME.get(frame, frame)


NAN = float("nan")


@dataclass(frozen=True)
class Takeoff:
    """Climb vertically from the hangar to the transit altitude."""

    latitude_deg: float
    longitude_deg: float
    altitude_amsl_m: float


@dataclass(frozen=True)
class ChangeSpeed:
    """Fly the following legs at this ground speed."""

    speed_mps: float


@dataclass(frozen=True)
class Waypoint:
    """Fly to a point and hold there `hold_s` seconds (0: pass through)."""

    latitude_deg: float
    longitude_deg: float
    altitude_amsl_m: float
    hold_s: float = 0.0
    acceptance_radius_m: float = 2.0


@dataclass(frozen=True)
class PointGimbalAt:
    """Keep the gimbal (and the nose) pointed at a location (DO_SET_ROI_LOCATION)."""

    latitude_deg: float
    longitude_deg: float
    altitude_amsl_m: float


@dataclass(frozen=True)
class GimbalNeutral:
    """Stop pointing at a region of interest (DO_SET_ROI_NONE)."""


@dataclass(frozen=True)
class StartPhotos:
    """Take a photo every `interval_s` until stopped (IMAGE_START_CAPTURE)."""

    interval_s: float


@dataclass(frozen=True)
class StopPhotos:
    """Stop taking photos (IMAGE_STOP_CAPTURE)."""


@dataclass(frozen=True)
class Land:
    """Descend and land; `precision` asks for precision landing on the hangar's marker."""

    latitude_deg: float
    longitude_deg: float
    altitude_amsl_m: float
    precision: bool = True


MissionItem = (
    Takeoff | ChangeSpeed | Waypoint | PointGimbalAt | GimbalNeutral | StartPhotos | StopPhotos | Land
)
Positional = Takeoff | Waypoint | Land
PRECISION_LAND_REQUIRED = 2.0  # PX4's PRECISION_LAND_MODE: 0 off, 1 opportunistic, 2 required


@dataclass(frozen=True)
class RawItem:
    """One MISSION_ITEM_INT: `x`, `y` are degrees * 1e7, `z` metres in `frame`."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int = 0

    @property
    def latitude_deg(self) -> float:
        return self.x / 1e7

    @property
    def longitude_deg(self) -> float:
        return self.y / 1e7

    def same_as(self, other: RawItem) -> bool:
        """Equal as the vehicle stores it: params and z as float32, NaN equal to NaN, a frame equal to its
        *_INT twin."""
        ints = ("seq", "command", "autocontinue", "x", "y", "mission_type")
        if any(getattr(self, f) != getattr(other, f) for f in ints):
            return False
        if frame_kind(self.frame) != frame_kind(other.frame):
            return False
        floats = ("param1", "param2", "param3", "param4", "z")
        return all(_same_float(getattr(self, f), getattr(other, f)) for f in floats)


def _same_float(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-4)


def _deg7(value: float) -> int:
    return round(value * 1e7)


def _raw(seq: int, command: int, p: Sequence[float], x: int = 0, y: int = 0, z: float = 0.0) -> RawItem:
    frame = FRAME_GLOBAL if command in _POSITIONAL_COMMANDS else FRAME_MISSION
    p1, p2, p3, p4 = (float(v) for v in p)
    return RawItem(seq, frame, command, int(seq == 0), 1, p1, p2, p3, p4, x, y, float(z))


def to_raw(items: Sequence[MissionItem]) -> list[RawItem]:
    """The MISSION_ITEM_INT list of a mission, numbered from 0, the first one current."""
    out: list[RawItem] = []
    for seq, item in enumerate(items):
        match item:
            case Takeoff(lat, lon, alt):
                r = _raw(seq, mavlink.MAV_CMD_NAV_TAKEOFF, (0, 0, 0, NAN), _deg7(lat), _deg7(lon), alt)
            case ChangeSpeed(speed):
                r = _raw(seq, mavlink.MAV_CMD_DO_CHANGE_SPEED, (1, speed, -1, 0))
            case Waypoint(lat, lon, alt, hold, accept):
                r = _raw(
                    seq, mavlink.MAV_CMD_NAV_WAYPOINT, (hold, accept, 0, NAN), _deg7(lat), _deg7(lon), alt
                )
            case PointGimbalAt(lat, lon, alt):
                r = _raw(seq, mavlink.MAV_CMD_DO_SET_ROI_LOCATION, (0, 0, 0, 0), _deg7(lat), _deg7(lon), alt)
            case GimbalNeutral():
                r = _raw(seq, mavlink.MAV_CMD_DO_SET_ROI_NONE, (0, 0, 0, 0))
            case StartPhotos(interval):
                r = _raw(seq, mavlink.MAV_CMD_IMAGE_START_CAPTURE, (0, interval, 0, 0))
            case StopPhotos():
                r = _raw(seq, mavlink.MAV_CMD_IMAGE_STOP_CAPTURE, (0, 0, 0, 0))
            case Land(lat, lon, alt, precision):
                mode = PRECISION_LAND_REQUIRED if precision else 0.0
                r = _raw(seq, mavlink.MAV_CMD_NAV_LAND, (0, mode, 0, NAN), _deg7(lat), _deg7(lon), alt)
        out.append(r)
    return out


def from_raw(raw: RawItem) -> MissionItem:
    """The typed record of one MISSION_ITEM_INT that `to_raw` can write; ValueError for anything else."""
    lat, lon, alt = raw.latitude_deg, raw.longitude_deg, float(raw.z)
    if raw.command in _POSITIONAL_COMMANDS and frame_kind(raw.frame) != FRAME_GLOBAL:
        raise ValueError(f"item {raw.seq}: frame {raw.frame}, expected MAV_FRAME_GLOBAL (AMSL)")
    match raw.command:
        case mavlink.MAV_CMD_NAV_TAKEOFF:
            return Takeoff(lat, lon, alt)
        case mavlink.MAV_CMD_DO_CHANGE_SPEED:
            return ChangeSpeed(float(raw.param2))
        case mavlink.MAV_CMD_NAV_WAYPOINT:
            return Waypoint(lat, lon, alt, float(raw.param1), float(raw.param2))
        case mavlink.MAV_CMD_DO_SET_ROI_LOCATION:
            return PointGimbalAt(lat, lon, alt)
        case mavlink.MAV_CMD_DO_SET_ROI_NONE:
            return GimbalNeutral()
        case mavlink.MAV_CMD_IMAGE_START_CAPTURE:
            return StartPhotos(float(raw.param2))
        case mavlink.MAV_CMD_IMAGE_STOP_CAPTURE:
            return StopPhotos()
        case mavlink.MAV_CMD_NAV_LAND:
            return Land(lat, lon, alt, raw.param2 == PRECISION_LAND_REQUIRED)
    raise ValueError(f"item {raw.seq}: MAVLink command {raw.command} is not one towerpatrol writes")


def same_mission(a: Sequence[RawItem], b: Sequence[RawItem]) -> bool:
    """Whether two item lists describe the same mission as the vehicle stores it."""
    return len(a) == len(b) and all(x.same_as(y) for x, y in zip(a, b, strict=True))


_POSITIONAL_COMMANDS = frozenset(
    {
        mavlink.MAV_CMD_NAV_TAKEOFF,
        mavlink.MAV_CMD_NAV_WAYPOINT,
        mavlink.MAV_CMD_NAV_LAND,
        mavlink.MAV_CMD_DO_SET_ROI_LOCATION,
    }
)
