"""The mock autopilot at the MAVLink level (pymavlink on a bare UDP socket, no MAVSDK in between)."""

from __future__ import annotations

import asyncio
import socket
import time
from collections.abc import Callable, Iterator
from dataclasses import astuple

import pytest
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission_raw import MissionItem, MissionRawAsync
from mavsdk.asyncio.plugins.param import ParamAsync, ParamError
from mavsdk.asyncio.plugins.telemetry import StatusTextType, TelemetryAsync
from pymavlink.dialects.v20 import common as mavlink

from mission.build import build_plan
from mission.items import Land, RawItem, Takeoff, Waypoint, same_mission, to_raw
from mission.mock.autopilot import MockAutopilot
from mission.mock.faults import Faults
from mission.mock.fleet import MockFleet
from mission.mock.kinematics import TAKEOFF_BELOW_HOME, custom_mode, mode_named
from mission.mock.link import parse_url
from mission.mock.params import PX4_FLOATS, PX4_INTS, bytewise_to_int
from mission.plan import MissionPlan, UavProfile
from tests.mission.conftest import mavsdk_to, start_mock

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
    caps = gcs.wait("AUTOPILOT_VERSION").capabilities
    assert caps & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert caps & mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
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


def test_the_fault_hooks_are_off_unless_the_mock_is_made_with_faults(paper_plan: MissionPlan) -> None:
    """A mock made without faults (as `towerpatrol run` flies one) has none of the test-only hooks: its
    link refuses a drop-out, and a fleet made without faults gives none to its vehicles; with faults,
    each vehicle has them (its own seed) and a drop-out cuts its link."""
    h = paper_plan.sorties[0].from_hangar
    plain = MockAutopilot("udpin://127.0.0.1:0", (h.lat_deg, h.lon_deg, 0.0), paper_plan.uav)
    faulty = MockAutopilot(
        "udpin://127.0.0.1:0", (h.lat_deg, h.lon_deg, 0.0), paper_plan.uav, faults=Faults(loss_in=0.1)
    )
    try:
        assert plain.faults is None
        with pytest.raises(RuntimeError, match="test-only fault hook"):
            plain.link.drop_for(1.0)
        assert not plain.link.is_dead()
        faulty.link.drop_for(1.0)
        assert faulty.link.is_dead()
    finally:
        plain.link.close()
        faulty.link.close()
    homes = [("udpin://127.0.0.1:0", (h.lat_deg, h.lon_deg, 0.0))] * 2
    with MockFleet(homes, paper_plan.uav) as fleet:
        assert [v.faults for v in fleet.vehicles] == [None, None]
    with MockFleet(homes, paper_plan.uav, faults=Faults(loss_in=0.1, seed=7)) as fleet:
        assert [v.faults for v in fleet.vehicles] == [
            Faults(loss_in=0.1, seed=7),
            Faults(loss_in=0.1, seed=8),
        ]


# --- parameters, clock, STATUSTEXT, refusal, ground --------------------------------------------------

UAV = UavProfile(10.0, 1800.0, 0.2)
HANGAR_A = (38.0, -3.0, 40.0)
HANGAR_B = (38.004, -3.0, 0.0)


def mock_at(home: tuple[float, float, float], speedup: float, **kw: object) -> MockAutopilot:
    return MockAutopilot("udpin://127.0.0.1:0", home, UAV, speedup=speedup, **kw).start()  # type: ignore[arg-type]


def to_mavsdk(items: list[RawItem]) -> list[MissionItem]:
    return [MissionItem(*astuple(r)[:12], 0) for r in items]


def test_params_are_read_and_set_through_mavsdk() -> None:
    """MAVSDK's param plugin reads PX4's defaults (floats, and ints bytewise), sets both kinds (the mock's
    table changes), lists them all, and gets no answer for an unknown name."""
    mock = mock_at(HANGAR_A, 1.0)

    async def main() -> None:
        async with mavsdk_to(mock) as system:
            param = ParamAsync(system)
            try:
                assert await param.get_param_float("MPC_XY_VEL_MAX") == 12.0
                assert await param.get_param_float("MPC_LAND_SPEED") == pytest.approx(0.7)
                assert await param.get_param_int("COM_LOW_BAT_ACT") == 3
                assert await param.get_param_int("COM_DL_LOSS_T") == 100
                await param.set_param_float("MPC_XY_VEL_MAX", 15.0)
                await param.set_param_int("NAV_DLL_ACT", 2)
                assert mock.params["MPC_XY_VEL_MAX"] == 15.0 and mock.params["NAV_DLL_ACT"] == 2
                assert await param.get_param_int("NAV_DLL_ACT") == 2
                everything = await param.get_all_params()
                assert {p.name for p in everything.float_params} == set(PX4_FLOATS)
                assert {p.name: p.value for p in everything.int_params} == {**PX4_INTS, "NAV_DLL_ACT": 2}
                with pytest.raises(ParamError):
                    await param.get_param_float("NO_SUCH_PARAM")
            finally:
                param.destroy()

    try:
        asyncio.run(main())
    finally:
        mock.stop()


def test_params_at_the_mavlink_level(vehicle: tuple[MockAutopilot, Gcs]) -> None:
    """PARAM_REQUEST_READ by index, PARAM_SET answered with PARAM_VALUE; an unknown name: silence."""
    mock, gcs = vehicle
    gcs.send(gcs.mav.param_request_read_encode(1, 1, b"", 0))
    first = gcs.wait("PARAM_VALUE")
    assert first.param_id == "MPC_XY_CRUISE" and first.param_value == 5.0 and first.param_index == 0
    assert first.param_count == len(mock.params)
    gcs.send(gcs.mav.param_request_read_encode(1, 1, b"RTL_TYPE", -1))
    rtl = gcs.wait("PARAM_VALUE", lambda m: m.param_id == "RTL_TYPE")
    assert rtl.param_type == mavlink.MAV_PARAM_TYPE_INT32 and bytewise_to_int(rtl.param_value) == 0
    gcs.send(gcs.mav.param_set_encode(1, 1, b"MPC_TKO_SPEED", 2.5, mavlink.MAV_PARAM_TYPE_REAL32))
    assert gcs.wait("PARAM_VALUE", lambda m: m.param_id == "MPC_TKO_SPEED").param_value == 2.5
    assert mock.params["MPC_TKO_SPEED"] == 2.5
    gcs.send(gcs.mav.param_request_read_encode(1, 1, b"NO_SUCH_PARAM", -1))
    with pytest.raises(AssertionError, match="no PARAM_VALUE"):
        gcs.wait("PARAM_VALUE", timeout_s=0.5)


def test_the_vehicle_clock_runs_at_the_speedup() -> None:
    """SYSTEM_TIME: time_unix_usec is the wall clock, time_boot_ms simulated time (speed-up x wall)."""
    mock = mock_at(HANGAR_A, 50.0)
    try:
        gcs = Gcs(mock.address[1])
        gcs.send(gcs.mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0))
        a = gcs.wait("SYSTEM_TIME")
        b = gcs.wait("SYSTEM_TIME", timeout_s=3.0)
        assert abs(a.time_unix_usec / 1e6 - time.time()) < 5.0
        ratio = (b.time_boot_ms - a.time_boot_ms) * 1000 / (b.time_unix_usec - a.time_unix_usec)
        assert ratio == pytest.approx(50.0, rel=0.1)
        pos = gcs.wait("GLOBAL_POSITION_INT")
        assert pos.time_boot_ms >= b.time_boot_ms
    finally:
        mock.stop()


def test_a_take_off_below_home_is_rejected_as_px4_does() -> None:
    """Started by MAVSDK, a mission whose take-off is below home is accepted (no error) but rejected
    with a critical STATUSTEXT: the vehicle stays on the ground, then disarms COM_DISARM_PRFLT s after
    arming (simulated seconds)."""
    mock = mock_at(HANGAR_A, 20.0)
    below = to_raw([Takeoff(*HANGAR_A[:2], 30.0), Waypoint(38.001, -3.0, 100.0)])

    async def main() -> None:
        async with mavsdk_to(mock) as system:
            mission, action, telemetry = MissionRawAsync(system), ActionAsync(system), TelemetryAsync(system)
            texts: list[tuple[StatusTextType, str]] = []

            async def collect() -> None:
                async for t in telemetry.subscribe_status_text():
                    texts.append((t.type, t.text))

            collector = asyncio.create_task(collect())
            await asyncio.sleep(0.1)  # subscribed before anything happens
            try:
                await mission.upload_mission(to_mavsdk(below))
                await action.arm()
                await mission.start_mission()  # accepted: no MissionRawError
                deadline = time.monotonic() + 10
                while mock.locked(lambda m: m.flight.armed) and time.monotonic() < deadline:
                    await asyncio.sleep(0.05)
                await asyncio.sleep(0.2)
                assert texts[0] == (StatusTextType.CRITICAL, TAKEOFF_BELOW_HOME)
            finally:
                collector.cancel()
                await asyncio.gather(collector, return_exceptions=True)
                for plugin in (mission, action, telemetry):
                    plugin.destroy()

    try:
        asyncio.run(main())
    finally:
        mock.stop()
    log = mock.log
    assert not mock.flight.armed and mock.flight.on_ground and mock.flight.alt == HANGAR_A[2]
    assert log.landings == [] and log.reached == [] and mock.battery.remaining == 1.0
    (armed,), (disarmed,) = log.times("armed", 1), log.times("armed", 0)
    assert disarmed - armed == pytest.approx(10.0, abs=0.5)
    assert any(sev == mavlink.MAV_SEVERITY_CRITICAL and text == TAKEOFF_BELOW_HOME
               for _, sev, text in log.statustexts)  # fmt: skip


def test_the_landed_altitude_is_the_ground_after_two_sorties() -> None:
    """A (40 m) -> B (0 m) -> A -> B over MAVLink: landed, GLOBAL_POSITION_INT reports the pad it stands
    on (the mock once reported 40 m AMSL while landed in the 0 m hangar); STATUSTEXT tells take-off,
    landing and the end of the mission."""
    mock = mock_at(HANGAR_A, 1000.0, swap_s=1.0)
    try:
        gcs = Gcs(mock.address[1])
        gcs.send(gcs.mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0))
        flag = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        for frm, to in ((HANGAR_A, HANGAR_B), (HANGAR_B, HANGAR_A), (HANGAR_A, HANGAR_B)):
            top = max(frm[2], to[2]) + 60.0
            items = to_raw([Takeoff(*frm[:2], top), Waypoint(*to[:2], top), Land(*to[:2], to[2], True)])
            assert gcs.upload(items).type == mavlink.MAV_MISSION_ACCEPTED
            assert gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == mavlink.MAV_RESULT_ACCEPTED
            assert gcs.command(mavlink.MAV_CMD_DO_SET_MODE, flag, 4, 4).result == mavlink.MAV_RESULT_ACCEPTED
            gcs.wait("HEARTBEAT", lambda m: not m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED, 10.0)
            pos = gcs.wait("GLOBAL_POSITION_INT")
            assert pos.alt == round(to[2] * 1000) and abs(pos.lat - round(to[0] * 1e7)) <= 2
            assert gcs.wait("EXTENDED_SYS_STATE").landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND
    finally:
        mock.stop()
    texts = [text for _, _, text in mock.log.statustexts]
    assert texts == ["Takeoff detected", "Landing detected", "Mission finished, landed"] * 3
    assert [round(alt, 6) for _, _, alt in mock.log.landings] == [0.0, 40.0, 0.0]


def test_hold_stops_the_mission_where_it_is_and_mission_mode_flies_it_on(paper_plan: MissionPlan) -> None:
    """DO_SET_MODE Hold (4, 3) in flight: the heartbeat reports Hold, the vehicle stops where it is while
    its battery drains; DO_SET_MODE Mission (4, 4) again flies on from the item it was flying."""
    h = paper_plan.sorties[0].from_hangar
    mock = start_mock((h.lat_deg, h.lon_deg, h.elevation_m), paper_plan, speedup=20.0)
    gcs = Gcs(mock.address[1])
    flag = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    try:
        gcs.send(gcs.mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0))
        gcs.upload(build_plan(paper_plan)[0].raw())
        gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        gcs.command(mavlink.MAV_CMD_DO_SET_MODE, flag, 4, 4)
        gcs.wait("MISSION_CURRENT", lambda m: m.seq >= 2, timeout_s=20)  # past the take-off, on a leg
        assert gcs.command(mavlink.MAV_CMD_DO_SET_MODE, flag, 4, 3).result == mavlink.MAV_RESULT_ACCEPTED
        gcs.wait("HEARTBEAT", lambda m: m.custom_mode == custom_mode("hold"))

        def now(m: MockAutopilot) -> tuple[float, float, float, float, int]:
            f = m.flight
            return f.lat, f.lon, f.alt, m.battery.remaining, f.current

        before = mock.locked(now)
        time.sleep(1.0)  # 20 simulated seconds
        after = mock.locked(now)
        assert isinstance(before, tuple) and isinstance(after, tuple)
        assert after[:3] == before[:3] and after[4] == before[4]
        assert after[3] < before[3] - 0.005  # about 20 s of a 2280 s battery drained
        assert not mock.flight.on_ground
        assert gcs.command(mavlink.MAV_CMD_DO_SET_MODE, flag, 4, 4).result == mavlink.MAV_RESULT_ACCEPTED
        gcs.wait("HEARTBEAT", lambda m: m.custom_mode == custom_mode("mission"))
        gcs.wait("MISSION_CURRENT", lambda m: m.seq == before[4] and m.mission_mode == 1)
        time.sleep(0.5)
        moved = mock.locked(now)
        assert isinstance(moved, tuple) and moved[:2] != before[:2]
        assert moved[4] >= before[4]  # on from the item it paused in, not from the start
    finally:
        mock.stop()
