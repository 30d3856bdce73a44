"""The vehicle side of the MAVLink mission protocol: upload, download, clear, with PX4's timing.

Upload: MISSION_COUNT -> MISSION_REQUEST_INT per item -> MISSION_ITEM_INT ... -> MISSION_ACK. A missing
item is re-requested every 250 ms (PX4's MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT); a transfer with no
progress for 5 s is dropped (MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT). When the ground station sends the
last item again (its MISSION_ACK was lost), the ACK is sent again. Only plain missions (type 0) are
stored; geofence and rally transfers are answered MAV_MISSION_UNSUPPORTED.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from mission.items import RawItem
from mission.mock.faults import Faults

RETRY_S = 0.25
PROTOCOL_TIMEOUT_S = 5.0
Send = Callable[[mavlink.MAVLink_message], None]

# As PX4 does, a download reports positional items in the *_INT twin of the frame they were uploaded in.
_DOWNLOADED_FRAME = {
    mavlink.MAV_FRAME_GLOBAL: mavlink.MAV_FRAME_GLOBAL_INT,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT: mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT: mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
}


@dataclass
class _Upload:
    partner: tuple[int, int]
    count: int
    received: list[RawItem] = field(default_factory=list)
    last_request: float = 0.0
    last_progress: float = 0.0


class MissionStore:
    """Holds the vehicle's mission and runs transfers; `on_mission` hears of every accepted mission."""

    def __init__(
        self,
        mav: mavlink.MAVLink,
        send: Send,
        faults: Faults | None,
        on_mission: Callable[[list[RawItem]], None],
        on_link_drop: Callable[[float], None],
    ):
        self._mav = mav
        self._send = send
        self._faults = faults
        self._on_mission = on_mission
        self._on_link_drop = on_link_drop
        self._upload: _Upload | None = None
        self._acked_last: tuple[tuple[int, int], int] | None = None
        self.items: list[RawItem] = []
        self.uploads_started = 0
        self.uploads_accepted = 0

    def handle(self, msg: mavlink.MAVLink_message) -> bool:
        """Process one mission-protocol message; False if `msg` is not one."""
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        kind = msg.get_type()
        if kind in ("MISSION_COUNT", "MISSION_REQUEST_LIST", "MISSION_CLEAR_ALL") and msg.mission_type != 0:
            self._ack(partner, mavlink.MAV_MISSION_UNSUPPORTED, msg.mission_type)
        elif kind == "MISSION_COUNT":
            self._start_upload(partner, msg.count)
        elif kind == "MISSION_ITEM_INT":
            self._item(partner, msg)
        elif kind == "MISSION_REQUEST_LIST":
            self._send(self._mav.mission_count_encode(*partner, len(self.items), 0))
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            self._send_item(partner, msg.seq)
        elif kind == "MISSION_CLEAR_ALL":
            self._upload = None
            self._commit(partner, [])
        elif kind == "MISSION_ACK":
            pass  # the end of a download: nothing to do
        else:
            return False
        return True

    def tick(self) -> None:
        """Re-request a missing item, or give up a stalled upload."""
        up = self._upload
        if up is None:
            return
        now = time.monotonic()
        if now - up.last_progress > PROTOCOL_TIMEOUT_S:
            self._upload = None
        elif now - up.last_request >= RETRY_S:
            self._request(up)

    def _ack(self, partner: tuple[int, int], result: int, mission_type: int = 0) -> None:
        self._send(self._mav.mission_ack_encode(*partner, result, mission_type))

    def _request(self, up: _Upload) -> None:
        up.last_request = time.monotonic()
        self._send(self._mav.mission_request_int_encode(*up.partner, len(up.received), 0))

    def _start_upload(self, partner: tuple[int, int], count: int) -> None:
        up = self._upload
        if up is not None and up.partner == partner and up.count == count and not up.received:
            self._request(up)  # the same MISSION_COUNT again: our request was lost
            return
        if count == 0:
            self._upload = None
            self._commit(partner, [])
            return
        self.uploads_started += 1
        self._upload = _Upload(partner, count, last_progress=time.monotonic())
        self._request(self._upload)

    def _item(self, partner: tuple[int, int], msg: mavlink.MAVLink_message) -> None:
        up = self._upload
        if up is None or up.partner != partner:
            if self._acked_last == (partner, msg.seq):
                self._ack(partner, mavlink.MAV_MISSION_ACCEPTED)
            return
        if msg.mission_type != 0 or msg.seq != len(up.received):
            self._request(up)
            return
        faults = self._faults
        if faults is not None and faults.refuse_item == msg.seq:
            self._upload = None
            self._ack(partner, mavlink.MAV_MISSION_DENIED)
            return
        up.received.append(
            RawItem(
                msg.seq,
                msg.frame,
                msg.command,
                msg.current,
                msg.autocontinue,
                msg.param1,
                msg.param2,
                msg.param3,
                msg.param4,
                msg.x,
                msg.y,
                msg.z,
                msg.mission_type,
            )
        )
        up.last_progress = time.monotonic()
        if faults is not None and faults.drop_link_at_item == msg.seq and self.uploads_started == 1:
            self._on_link_drop(faults.drop_link_s)
        if len(up.received) == up.count:
            self._upload = None
            self._acked_last = (partner, msg.seq)
            self._commit(partner, up.received)
        else:
            self._request(up)

    def _commit(self, partner: tuple[int, int], items: list[RawItem]) -> None:
        self.items = list(items)
        self.uploads_accepted += 1
        self._ack(partner, mavlink.MAV_MISSION_ACCEPTED)
        self._on_mission(self.items)

    def _send_item(self, partner: tuple[int, int], seq: int) -> None:
        if not 0 <= seq < len(self.items):
            self._ack(partner, mavlink.MAV_MISSION_INVALID_SEQUENCE)
            return
        r = self.items[seq]
        self._send(
            self._mav.mission_item_int_encode(
                *partner,
                r.seq,
                _DOWNLOADED_FRAME.get(r.frame, r.frame),
                r.command,
                r.current,
                r.autocontinue,
                r.param1,
                r.param2,
                r.param3,
                r.param4,
                r.x,
                r.y,
                r.z,
                0,
            )
        )
