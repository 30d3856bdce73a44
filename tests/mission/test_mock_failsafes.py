"""PX4's failsafes in the mock autopilot: the low-battery failsafe as COM_LOW_BAT_ACT says and the GNSS
loss, seen over real UDP through MAVSDK (flight mode, health, status texts, where it lands); then the
rules behind them, stepped directly in simulated time."""

from __future__ import annotations

import asyncio
import time
from collections.abc import AsyncGenerator, Callable
from dataclasses import astuple, dataclass, field
from typing import Any

import pytest
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission_raw import MissionItem, MissionRawAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import FlightMode, StatusTextType, TelemetryAsync

from mission.geodesy import distance_m, offset
from mission.items import Land, RawItem, Takeoff, Waypoint, to_raw
from mission.mock import failsafe
from mission.mock.autopilot import MockAutopilot
from mission.mock.battery import Battery
from mission.mock.faults import Faults
from mission.mock.kinematics import Flight, FlightEvents
from mission.mock.params import Params
from mission.plan import UavProfile
from tests.mission.conftest import EXTERNAL_URL, mavsdk_to

pytestmark = pytest.mark.skipif(bool(EXTERNAL_URL), reason="needs the mock's battery and GNSS faults")

UAV = UavProfile(10.0, 1800.0, 0.2)
HOME = (38.0, -3.0, 100.0)
W = offset(HOME[0], HOME[1], 0.0, 40.0)  # a waypoint 40 m north, held at 30 m
B = offset(HOME[0], HOME[1], 0.0, 80.0)  # where the mission lands
FAR = offset(HOME[0], HOME[1], 0.0, 400.0)
LEVELS = {"BAT_LOW_THR": 0.5, "BAT_CRIT_THR": 0.4, "BAT_EMERGEN_THR": 0.05}
"""With the pack draining 10x (180 s in the air): low at 90 s, critical at 108 s, emergency at 171 s."""


def sortie(hold_s: float = 200.0) -> list[RawItem]:
    return to_raw([Takeoff(*HOME[:2], 130.0), Waypoint(*W, 130.0, hold_s), Land(*B, HOME[2])])


def long_leg(hold_s: float = 0.0) -> list[RawItem]:
    return to_raw([Takeoff(*HOME[:2], 130.0), Waypoint(*FAR, 130.0, hold_s), Land(*FAR, HOME[2])])


# --- over UDP, through MAVSDK -----------------------------------------------------------------------


@dataclass
class Seen:
    """What a MAVSDK ground station saw of one flight."""

    texts: list[tuple[StatusTextType, str]] = field(default_factory=list)
    modes: list[str] = field(default_factory=list)
    """Flight modes as they came, each change once."""
    position_ok: list[tuple[bool, bool]] = field(default_factory=list)
    """(in the air, health.is_global_position_ok) at each health report."""
    track: list[tuple[float, float, float]] = field(default_factory=list)
    """(lat, lon, height over home) at each position report."""
    in_air: bool = False

    def mode(self, m: Any) -> None:
        name = FlightMode(m).name
        if not self.modes or self.modes[-1] != name:
            self.modes.append(name)

    def since_mission(self) -> list[str]:
        return self.modes[self.modes.index("MISSION") :]

    def landed_at(self) -> tuple[float, float]:
        lat, lon, height = self.track[-1]
        assert abs(height) < 0.5, self.track[-1]
        return lat, lon


async def _follow(stream: AsyncGenerator[Any, None], on: Callable[[Any], None]) -> None:
    async for value in stream:
        on(value)


def fly(
    faults: Faults,
    speedup: float,
    items: list[RawItem],
    params: dict[str, float],
    until: Callable[[Seen], bool] = lambda seen: True,
) -> tuple[Seen, MockAutopilot]:
    """On a mock with `faults`: set PX4 `params` over MAVLink, fly `items` as a mission through MAVSDK,
    and watch until the vehicle has flown, is disarmed and `until` holds (30 s at most)."""
    mock = MockAutopilot("udpin://127.0.0.1:0", HOME, UAV, speedup=speedup, faults=faults).start()
    seen = Seen()

    def text(s: Any) -> None:
        seen.texts.append((s.type, s.text))

    def health(h: Any) -> None:
        seen.position_ok.append((seen.in_air, h.is_global_position_ok))

    def position(p: Any) -> None:
        seen.track.append((p.latitude_deg, p.longitude_deg, p.relative_altitude_m))

    def in_air(flag: bool) -> None:
        seen.in_air = flag

    async def main() -> None:
        async with mavsdk_to(mock) as system:
            mission, action = MissionRawAsync(system), ActionAsync(system)
            param, t = ParamAsync(system), TelemetryAsync(system)
            watchers = [
                asyncio.create_task(_follow(t.subscribe_status_text(), text)),
                asyncio.create_task(_follow(t.subscribe_flight_mode(), seen.mode)),
                asyncio.create_task(_follow(t.subscribe_in_air(), in_air)),
                asyncio.create_task(_follow(t.subscribe_health(), health)),
                asyncio.create_task(_follow(t.subscribe_position(), position)),
            ]
            try:
                for name, value in params.items():
                    if mock.params.is_int(name):
                        await param.set_param_int(name, int(value))
                    else:
                        await param.set_param_float(name, value)
                await mission.upload_mission([MissionItem(*astuple(r)[:12], 0) for r in items])
                await action.arm()
                await mission.start_mission()
                deadline, flown = time.monotonic() + 30, False
                while not (flown and not await t.armed() and until(seen)):
                    assert time.monotonic() < deadline, f"the flight did not end as expected: {seen}"
                    flown = flown or seen.in_air
                    await asyncio.sleep(0.05)
                await asyncio.sleep(0.3)  # the position reports after the touch-down
            finally:
                for w in watchers:
                    w.cancel()
                await asyncio.gather(*watchers, return_exceptions=True)
                for plugin in (mission, action, param, t):
                    plugin.destroy()

    try:
        asyncio.run(main())
    finally:
        mock.stop()
    return seen, mock


@pytest.mark.parametrize(
    ("action", "word", "mode", "lands_at"),
    [(3, "RTL", "RETURN_TO_LAUNCH", HOME[:2]), (2, "land", "LAND", W)],
)
def test_a_critical_battery_returns_or_lands_as_com_low_bat_act_says(
    action: int, word: str, mode: str, lands_at: tuple[float, float]
) -> None:
    """A pack draining 10x, PX4's battery levels and COM_LOW_BAT_ACT set over MAVLink: below the low
    level PX4's warning; below the critical level the announced hold of COM_FAIL_ACT_T (5 s), then
    return (3: lands at home, where it armed) or land in place (2: at the waypoint it held over),
    before the emergency level."""
    seen, _ = fly(Faults(battery_factor=10.0), 200.0, sortie(), {**LEVELS, "COM_LOW_BAT_ACT": action})
    assert (StatusTextType.WARNING, "Low battery level, return advised") in seen.texts
    assert [text for kind, text in seen.texts if kind == StatusTextType.CRITICAL] == [
        f"Critical battery level: switching to {word} in 5 seconds",
        f"Critical battery level: switching to {word}",
    ]
    assert seen.since_mission() == ["MISSION", "HOLD", mode]
    assert distance_m(*seen.landed_at(), *lands_at) < 1.0
    assert not any("Emergency" in text for _, text in seen.texts)


def test_com_low_bat_act_0_only_warns_and_the_mission_flies_on() -> None:
    """COM_LOW_BAT_ACT 0: one warning at each level, and the mission flies on to its own landing."""
    seen, _ = fly(Faults(battery_factor=10.0), 200.0, sortie(), {**LEVELS, "COM_LOW_BAT_ACT": 0})
    assert [(kind, text) for kind, text in seen.texts if "battery" in text] == [
        (StatusTextType.WARNING, "Low battery level, return advised"),
        (StatusTextType.CRITICAL, "Critical battery level, land now"),
        (StatusTextType.EMERGENCY, "Emergency battery level, land immediately"),
    ]
    assert seen.since_mission() == ["MISSION"]
    assert distance_m(*seen.landed_at(), *B) < 1.0
    assert (StatusTextType.INFO, "Mission finished, landed") in seen.texts


def test_a_gnss_loss_in_flight_descends_in_place() -> None:
    """The GNSS signal lost 60 s after take-off, on a 400 m leg, for 2.5 s of wall clock: MAVSDK's health
    has no global position while it flies; after EKF2_NOAID_TOUT (5 s) PX4 gives up dead-reckoning
    and, with no position to return or land by, descends where it is (Land mode), saying so; it never
    reaches the mission's landing; when the signal is back the health is good again."""
    seen, mock = fly(
        Faults(gps_loss_after_s=60.0, gps_loss_s=2.5), 50.0, long_leg(), {},
        until=lambda seen: bool(seen.position_ok) and seen.position_ok[-1][1],
    )  # fmt: skip
    assert (True, True) in seen.position_ok and (True, False) in seen.position_ok
    assert (StatusTextType.ERROR, failsafe.GNSS_STOPPED) in seen.texts
    assert (StatusTextType.CRITICAL, failsafe.DESCEND) in seen.texts
    assert seen.since_mission() == ["MISSION", "LAND"]
    lat, lon = seen.landed_at()
    assert 100.0 < distance_m(lat, lon, *HOME[:2]) < 350.0  # on the leg: neither home nor its end
    descent = [(a, b) for a, b, h in seen.track if h < 25.0 and distance_m(a, b, *HOME[:2]) > 10.0]
    assert descent and max(distance_m(a, b, lat, lon) for a, b in descent) < 1.0  # straight down
    said = {text: t for t, _, text in mock.log.statustexts}
    assert said[failsafe.DESCEND] - said[failsafe.GNSS_STOPPED] == pytest.approx(5.0)


# --- the rules, stepped directly --------------------------------------------------------------------


def flight(params: dict[str, float], factor: float = 10.0) -> tuple[Flight, dict[str, list[float]]]:
    """A flight at HOME and what it says: text -> the simulated times it said it."""
    said: dict[str, list[float]] = {}
    f = Flight(HOME, Params(params), Battery(UAV.endurance_s, factor))
    f.events = FlightEvents(status=lambda severity, text: said.setdefault(text, []).append(f.clock))
    return f, said


def start(f: Flight, items: list[RawItem]) -> None:
    f.set_mission(items)
    assert f.arm() and f.set_mode("mission")


def run(f: Flight, until_s: float = 3000.0, dt: float = 3.0) -> None:
    while f.armed and f.clock < until_s:
        f.step(dt)


def battery_texts(said: dict[str, list[float]]) -> dict[str, list[float]]:
    return {text: times for text, times in said.items() if "battery" in text}


def test_each_battery_level_counts_once_at_its_time_until_a_fresh_pack() -> None:
    """Levels act at their simulated time, whatever the step, once: a second flight on the same pack
    hears only the next level; after a swap the levels count again."""
    f, said = flight({**LEVELS, "COM_LOW_BAT_ACT": 0})
    start(f, sortie(hold_s=60.0))
    run(f)
    assert battery_texts(said) == {
        "Low battery level, return advised": [pytest.approx(90.0)],
        "Critical battery level, land now": [pytest.approx(108.0)],
    }
    said.clear()
    start(f, sortie(hold_s=60.0))
    run(f)
    assert list(battery_texts(said)) == ["Emergency battery level, land immediately"]
    f.battery.swap()
    said.clear()
    start(f, sortie(hold_s=60.0))
    run(f)
    assert len(battery_texts(said)) == 2


def test_an_emergency_during_a_battery_return_lands_at_once() -> None:
    """COM_LOW_BAT_ACT 3 and a return too long for the pack: RTL after the 5 s hold, then at the
    emergency level land where it is, without a second hold (a failsafe already flies)."""
    f, said = flight({"BAT_LOW_THR": 0.5, "BAT_CRIT_THR": 0.1, "BAT_EMERGEN_THR": 0.05})
    start(f, long_leg(hold_s=1000.0))
    run(f)
    assert said["Critical battery level: switching to RTL in 5 seconds"] == [pytest.approx(162.0)]
    assert said["Critical battery level: switching to RTL"] == [pytest.approx(167.0)]
    assert said["Emergency battery level: switching to land"] == [pytest.approx(171.0)]
    assert f.on_ground and distance_m(f.lat, f.lon, *FAR) > 5.0 and distance_m(f.lat, f.lon, *HOME[:2]) > 100


@pytest.mark.parametrize(("back_s", "descends"), [(50.0, True), (33.0, False)])
def test_gnss_back_gives_the_mission_back(back_s: float, descends: bool) -> None:
    """Lost 30 s after arming: after EKF2_NOAID_TOUT Descend sinks at MPC_LAND_SPEED; the GNSS back in
    the air gives the mission back (PX4's mode fallback clears). Back within EKF2_NOAID_TOUT, nothing
    but the texts."""
    f, said = flight({}, factor=1.0)
    start(f, long_leg())
    run(f, 30.0, 1.0)
    f.failsafes.lose_gps(f)
    run(f, back_s, 1.0)
    assert f.sinking == descends
    if descends:
        assert f.velocity_ned == (0.0, 0.0, pytest.approx(0.7))
    f.failsafes.regain_gps(f)
    assert f.mode == "mission"
    run(f)
    assert distance_m(f.lat, f.lon, *FAR) < 0.1 and f.on_ground
    assert (failsafe.DESCEND in said) == descends
    assert failsafe.GNSS_STOPPED in said and failsafe.GNSS_STARTED in said


@pytest.mark.parametrize(
    "faults",
    [{"gps_loss_after_s": -1.0}, {"gps_loss_s": -1.0}, {"gps_loss_s": float("nan")}, {"gps_loss_flight": 0}],
)
def test_gnss_loss_faults_are_validated(faults: dict[str, float]) -> None:
    with pytest.raises(ValueError, match="fault gps_loss"):
        Faults(**faults)  # type: ignore[arg-type]
