"""The mock autopilot at the MAVLink level (pymavlink on a bare UDP socket, no MAVSDK in between)."""

from __future__ import annotations

import socket
import time
from collections.abc import Callable, Iterator
from dataclasses import astuple

import pytest
from pymavlink.dialects.v20 import common as mavlink

from mission.build import build_plan
from mission.items import RawItem, same_mission
from mission.mock.autopilot import MockAutopilot
from mission.mock.faults import Faults
from mission.mock.kinematics import custom_mode, mode_named
from mission.mock.link import parse_url
from mission.plan import MissionPlan
from tests.mission.conftest import start_mock

Message = mavlink.MAVLink_message


class Gcs:
    """A bare ground station: sends and waits for MAVLink messages over UDP."""

    def __init__(self, port: int):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.peer = ("127.0.0.1", port)
        self.mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        self.mav.robust_parsing = True

    def send(self, msg: Message) -> None:
        self.sock.sendto(msg.pack(self.mav), self.peer)

    def send_item(self, r: RawItem) -> None:
        self.send(self.mav.mission_item_int_encode(1, 1, *astuple(r)[:12], 0))

    def drain(self) -> None:
        """Forget what has arrived so far."""
        while True:
            try:
                self.sock.recv(65535)
            except TimeoutError:
                return

    def wait(
        self, kinds: str | set[str], where: Callable[[Message], bool] = lambda m: True, timeout_s: float = 3.0
    ) -> Message:
        wanted = {kinds} if isinstance(kinds, str) else kinds
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                data = self.sock.recv(65535)
            except TimeoutError:
                continue
            for msg in self.mav.parse_buffer(data) or []:
                if msg.get_type() in wanted and where(msg):
                    return msg
        raise AssertionError(f"no {' or '.join(sorted(wanted))} within {timeout_s} s")

    def command(self, command: int, *params: float) -> Message:
        p = [*params, *[0.0] * (7 - len(params))]
        self.send(self.mav.command_long_encode(1, 1, command, 0, *p))
        return self.wait("COMMAND_ACK", lambda m: m.command == command)

    def upload(self, items: list[RawItem]) -> Message:
        """Answer each request until the vehicle sends its MISSION_ACK."""
        self.send(self.mav.mission_count_encode(1, 1, len(items), 0))
        while True:
            msg = self.wait({"MISSION_REQUEST_INT", "MISSION_ACK"})
            if msg.get_type() == "MISSION_ACK":
                return msg
            self.send_item(items[msg.seq])


@pytest.fixture()
def vehicle(paper_plan: MissionPlan) -> Iterator[tuple[MockAutopilot, Gcs]]:
    h = paper_plan.sorties[0].from_hangar
    mock = start_mock((h.lat_deg, h.lon_deg, h.elevation_m), paper_plan, speedup=1.0)
    gcs = Gcs(mock.address[1])
    gcs.send(gcs.mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0))
    try:
        yield mock, gcs
    finally:
        mock.stop()


def test_it_announces_itself_as_a_px4_quadrotor(vehicle: tuple[MockAutopilot, Gcs]) -> None:
    """HEARTBEAT says PX4 quadrotor with a PX4 custom mode; AUTOPILOT_VERSION and HOME come on request."""
    _, gcs = vehicle
    hb = gcs.wait("HEARTBEAT")
    assert hb.type == mavlink.MAV_TYPE_QUADROTOR and hb.autopilot == mavlink.MAV_AUTOPILOT_PX4
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert mode_named((hb.custom_mode >> 16) & 0xFF, hb.custom_mode >> 24) == "hold"
    ack = gcs.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert gcs.wait("AUTOPILOT_VERSION").capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    gcs.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_HOME_POSITION)
    assert gcs.wait("HOME_POSITION").latitude != 0
    assert gcs.command(31000).result == mavlink.MAV_RESULT_UNSUPPORTED


def test_message_intervals_are_honoured(vehicle: tuple[MockAutopilot, Gcs]) -> None:
    """SET_MESSAGE_INTERVAL -1 stops a stream, and the ACK comes first."""
    _, gcs = vehicle
    gcs.wait("GLOBAL_POSITION_INT")
    ack = gcs.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, -1)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    time.sleep(0.3)
    gcs.drain()
    with pytest.raises(AssertionError, match="no GLOBAL_POSITION_INT"):
        gcs.wait("GLOBAL_POSITION_INT", timeout_s=0.5)


def test_upload_download_clear(vehicle: tuple[MockAutopilot, Gcs], paper_plan: MissionPlan) -> None:
    """A mission uploaded item by item is acknowledged, downloaded unchanged, and cleared."""
    mock, gcs = vehicle
    items = build_plan(paper_plan)[0].raw()
    assert gcs.upload(items).type == mavlink.MAV_MISSION_ACCEPTED
    gcs.send(gcs.mav.mission_request_list_encode(1, 1, 0))
    count = gcs.wait("MISSION_COUNT").count
    got = []
    for seq in range(count):
        gcs.send(gcs.mav.mission_request_int_encode(1, 1, seq, 0))
        m = gcs.wait("MISSION_ITEM_INT", lambda m, s=seq: m.seq == s)
        got.append(RawItem(m.seq, m.frame, m.command, m.current, m.autocontinue, m.param1, m.param2,
                           m.param3, m.param4, m.x, m.y, m.z))  # fmt: skip
    assert same_mission(got, items)
    gcs.send(gcs.mav.mission_clear_all_encode(1, 1, 0))
    assert gcs.wait("MISSION_ACK").type == mavlink.MAV_MISSION_ACCEPTED
    assert mock.store.items == []


def test_a_lost_item_is_requested_again(vehicle: tuple[MockAutopilot, Gcs]) -> None:
    """If the ground station never answers a request, the vehicle requests the same item again."""
    _, gcs = vehicle
    gcs.send(gcs.mav.mission_count_encode(1, 1, 2, 0))
    first = gcs.wait("MISSION_REQUEST_INT")
    again = gcs.wait("MISSION_REQUEST_INT")
    assert first.seq == again.seq == 0


def test_a_repeated_last_item_gets_its_ack_again(
    vehicle: tuple[MockAutopilot, Gcs], paper_plan: MissionPlan
) -> None:
    """When the final ACK is lost and the ground station sends the last item again, the ACK is repeated."""
    _, gcs = vehicle
    items = build_plan(paper_plan)[0].raw()[:3]
    gcs.upload(items)
    gcs.send_item(items[-1])
    assert gcs.wait("MISSION_ACK").type == mavlink.MAV_MISSION_ACCEPTED


def test_geofence_transfers_are_unsupported(vehicle: tuple[MockAutopilot, Gcs]) -> None:
    """Only plain missions are stored: a geofence upload is answered MAV_MISSION_UNSUPPORTED."""
    _, gcs = vehicle
    gcs.send(gcs.mav.mission_count_encode(1, 1, 3, mavlink.MAV_MISSION_TYPE_FENCE))
    assert gcs.wait("MISSION_ACK").type == mavlink.MAV_MISSION_UNSUPPORTED


def test_modes_and_arming(vehicle: tuple[MockAutopilot, Gcs], paper_plan: MissionPlan) -> None:
    """Mission mode needs a mission; arming shows in the heartbeat; DO_SET_MODE mission starts it."""
    mock, gcs = vehicle
    main, sub = 4, 4
    flag = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert gcs.command(mavlink.MAV_CMD_DO_SET_MODE, flag, main, sub).result == mavlink.MAV_RESULT_DENIED
    gcs.upload(build_plan(paper_plan)[0].raw())
    assert gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
    gcs.wait("HEARTBEAT", lambda m: bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED))
    assert gcs.command(mavlink.MAV_CMD_DO_SET_MODE, flag, main, sub).result == mavlink.MAV_RESULT_ACCEPTED
    hb = gcs.wait("HEARTBEAT", lambda m: m.custom_mode == custom_mode("mission"))
    assert hb.system_status == mavlink.MAV_STATE_ACTIVE
    gcs.wait("EXTENDED_SYS_STATE", lambda m: m.landed_state == mavlink.MAV_LANDED_STATE_IN_AIR)
    assert gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0).result == mavlink.MAV_RESULT_DENIED  # in air
    assert gcs.command(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH).result == mavlink.MAV_RESULT_ACCEPTED
    assert mock.flight.mode == "rtl"


def test_a_refused_item_ends_the_upload(paper_plan: MissionPlan) -> None:
    """With --refuse-item 2 the vehicle answers item 2 with MAV_MISSION_DENIED and keeps no mission."""
    h = paper_plan.sorties[0].from_hangar
    mock = start_mock((h.lat_deg, h.lon_deg, 0.0), paper_plan, Faults(refuse_item=2), speedup=1.0)
    try:
        gcs = Gcs(mock.address[1])
        assert gcs.upload(build_plan(paper_plan)[0].raw()).type == mavlink.MAV_MISSION_DENIED
    finally:
        mock.stop()
    assert mock.store.items == []


def test_link_urls_are_validated() -> None:
    """A link URL must be udpin:// or udpout:// with host and port; the error quotes the URL."""
    assert parse_url("udpin://127.0.0.1:0") == ("udpin", "127.0.0.1", 0)
    for bad in ("tcp://127.0.0.1:5760", "udpin://127.0.0.1", "udpout://:x"):
        with pytest.raises(ValueError, match="link URL"):
            parse_url(bad)
    with pytest.raises(ValueError, match="loss_in"):
        Faults(loss_in=1.5)
