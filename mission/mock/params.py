"""The mock's PX4 parameters: the few that shape a multicopter mission, with PX4 v1.17's defaults.

The flight (`mission.mock.kinematics`) reads them on every step, so a PARAM_SET changes the behaviour at
once. Values travel over MAVLink as PX4 sends them: REAL32 parameters as floats, INT32 parameters
"bytewise" (the int's four bytes reinterpreted as the float field: PARAM_ENCODE_BYTEWISE).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterator, Mapping

from pymavlink.dialects.v20 import common as mavlink

REAL32 = mavlink.MAV_PARAM_TYPE_REAL32
INT32 = mavlink.MAV_PARAM_TYPE_INT32

# PX4 v1.17 SITL (SIH quadrotor) defaults, as read from the real vehicle. Order gives param_index.
PX4_FLOATS: dict[str, float] = {
    "MPC_XY_CRUISE": 5.0,
    "MPC_XY_VEL_MAX": 12.0,
    "MPC_Z_VEL_MAX_UP": 3.0,
    "MPC_Z_VEL_MAX_DN": 1.5,
    "MPC_Z_V_AUTO_UP": 3.0,
    "MPC_Z_V_AUTO_DN": 1.5,
    "MPC_TKO_SPEED": 1.5,
    "MPC_LAND_SPEED": 0.7,
    "MPC_LAND_ALT1": 10.0,
    "MPC_LAND_ALT2": 5.0,
    "NAV_ACC_RAD": 2.0,
    "MPC_ACC_HOR": 3.0,
    "COM_DISARM_LAND": 2.0,
    "COM_DISARM_PRFLT": 10.0,
    "BAT_LOW_THR": 0.15,
    "BAT_CRIT_THR": 0.07,
    "BAT_EMERGEN_THR": 0.05,
    "RTL_RETURN_ALT": 30.0,
    "MIS_TAKEOFF_ALT": 2.5,
    "PLD_SRCH_TOUT": 10.0,
    "COM_RC_LOSS_T": 10.0,
    "COM_FAIL_ACT_T": 5.0,  # the failsafe delay (mission.mock.failsafe), PX4's default
}
PX4_INTS: dict[str, int] = {
    "NAV_DLL_ACT": 0,
    "COM_DL_LOSS_T": 100,
    "COM_LOW_BAT_ACT": 3,
    "NAV_RCL_ACT": 2,
    "RTL_TYPE": 0,
    "EKF2_NOAID_TOUT": 5_000_000,  # us of dead reckoning after a GNSS loss, PX4's default
}


def int_to_bytewise(value: int) -> float:
    """The float whose four bytes are the int32 `value` (PX4's encoding of an int in PARAM_VALUE)."""
    return float(struct.unpack("<f", struct.pack("<i", value))[0])


def bytewise_to_int(value: float) -> int:
    """The int32 whose four bytes a bytewise-encoded float carries."""
    return int(struct.unpack("<i", struct.pack("<f", value))[0])


class Params:
    """The parameter table: named values, each REAL32 or INT32, indexed in a fixed order."""

    def __init__(self, overrides: Mapping[str, float] | None = None):
        self._values: dict[str, float] = {**PX4_FLOATS, **{k: float(v) for k, v in PX4_INTS.items()}}
        self._names = list(self._values)
        for name, value in (overrides or {}).items():
            if not self.set(name, value):
                raise ValueError(f"parameter {name!r}: unknown, or value {value!r} is not finite")

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def __contains__(self, name: object) -> bool:
        return name in self._values

    def __len__(self) -> int:
        return len(self._names)

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def get(self, name: str) -> float | None:
        return self._values.get(name)

    def is_int(self, name: str) -> bool:
        return name in PX4_INTS

    def param_type(self, name: str) -> int:
        """MAV_PARAM_TYPE of `name`."""
        return INT32 if self.is_int(name) else REAL32

    def index(self, name: str) -> int | None:
        return self._names.index(name) if name in self._values else None

    def name_at(self, index: int) -> str | None:
        return self._names[index] if 0 <= index < len(self._names) else None

    def set(self, name: str, value: float) -> bool:
        """Set `name` (an int parameter is rounded); False, changing nothing, if unknown or not finite."""
        if name not in self._values or not math.isfinite(value):
            return False
        self._values[name] = float(round(value)) if self.is_int(name) else float(value)
        return True

    def set_from_mavlink(self, name: str, wire_value: float, wire_type: int) -> bool:
        """Set from a PARAM_SET: INT32-family types carry the int bytewise, REAL32 a float."""
        if name not in self._values:
            return False
        if wire_type in (
            mavlink.MAV_PARAM_TYPE_INT32,
            mavlink.MAV_PARAM_TYPE_UINT32,
            mavlink.MAV_PARAM_TYPE_INT16,
            mavlink.MAV_PARAM_TYPE_UINT16,
            mavlink.MAV_PARAM_TYPE_INT8,
            mavlink.MAV_PARAM_TYPE_UINT8,
        ):
            return self.set(name, float(bytewise_to_int(wire_value)))
        return self.set(name, wire_value)

    def wire_value(self, name: str) -> float:
        """The PARAM_VALUE float field of `name`: the float, or the int bytewise."""
        value = self._values[name]
        return int_to_bytewise(int(value)) if self.is_int(name) else value
