"""The weather gate: `hold_reason` on its own, and the Dispatcher holding sorties on the ground on the
in-process mock autopilot (held, cleared and flown; held too long and failed; aborted while held)."""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import replace
from datetime import UTC, datetime
from typing import Any

import pytest

from mission.dispatch import Dispatcher, SimulatedHangar
from mission.mock.autopilot import MockAutopilot
from mission.plan import MissionPlan
from mission.store import DispatchEvent, DispatchState, InMemoryStore, Status, Step
from mission.weather import Conditions, WeatherLimits, WeatherUnavailable, hold_reason
from tests.mission.conftest import start_mock, url_of

NOON = datetime(2025, 3, 14, 12, tzinfo=UTC)
LIMITS = WeatherLimits(max_wind_mps=10.0, max_gust_mps=12.0, max_precipitation_mm_h=0.5)


def weather(wind: float = 3.0, gusts: float = 5.0, rain: float = 0.0) -> Conditions:
    return Conditions(NOON, wind, 220.0, gusts, rain)


CALM = weather()
GUSTY = weather(wind=8.0, gusts=14.2)


# --- hold_reason --------------------------------------------------------------------------------


def test_calm_weather_and_values_at_the_limits_fly() -> None:
    """Nothing above a limit (equal counts as within): no reason to hold."""
    assert hold_reason(CALM, LIMITS) is None
    assert hold_reason(weather(wind=10.0, gusts=12.0, rain=0.5), LIMITS) is None


@pytest.mark.parametrize(
    ("conditions", "reason"),
    [
        (GUSTY, "gusts 14.2 m/s above the 12.0 m/s limit"),
        (weather(wind=11.3, gusts=11.9), "wind 11.3 m/s above the 10.0 m/s limit"),
        (weather(rain=1.4), "precipitation 1.4 mm/h above the 0.5 mm/h limit"),
        (weather(gusts=12.04), "gusts 12.04 m/s above the 12.00 m/s limit"),
        (
            weather(wind=10.5, gusts=13.0, rain=0.6),
            "wind 10.5 m/s above the 10.0 m/s limit; gusts 13.0 m/s above the 12.0 m/s limit; "
            "precipitation 0.6 mm/h above the 0.5 mm/h limit",
        ),
    ],
)
def test_hold_reason_names_each_value_above_its_limit(conditions: Conditions, reason: str) -> None:
    """Each value above its limit is named with both numbers and units, in one line."""
    assert hold_reason(conditions, LIMITS) == reason


def test_an_infinite_limit_is_no_limit() -> None:
    """math.inf switches a limit off; the others still apply."""
    limits = WeatherLimits(max_gust_mps=math.inf, max_precipitation_mm_h=math.inf)
    assert hold_reason(weather(gusts=40.0, rain=20.0), limits) is None
    assert hold_reason(weather(wind=12.0, gusts=40.0), limits) == "wind 12.0 m/s above the 10.0 m/s limit"


@pytest.mark.parametrize(
    "kw",
    [
        {"max_wind_mps": 0.0},
        {"max_gust_mps": -1.0},
        {"max_wind_mps": math.nan},
        {"max_precipitation_mm_h": -0.1},
        {"max_precipitation_mm_h": math.nan},
    ],
)
def test_invalid_limits_are_refused(kw: dict[str, float]) -> None:
    """Zero, negative or NaN limits are a ValueError naming the limit."""
    with pytest.raises(ValueError, match=next(iter(kw))):
        WeatherLimits(**kw)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"time": datetime(2025, 3, 14, 12)}, "time zone"),
        ({"wind_speed_mps": -1.0}, "wind_speed_mps"),
        ({"gusts_mps": math.nan}, "gusts_mps"),
        ({"precipitation_mm": math.inf}, "precipitation_mm"),
        ({"wind_from_deg": 361.0}, "wind_from_deg"),
    ],
)
def test_invalid_conditions_are_refused(kw: dict[str, Any], match: str) -> None:
    """Conditions without a time zone, or with a value out of range, are a ValueError naming it."""
    with pytest.raises(ValueError, match=match):
        replace(CALM, **kw)


# --- the Dispatcher ------------------------------------------------------------------------------


class ScriptedWeather:
    """A `WeatherSource` reporting `script` one poll after the other (the last one from then on); an
    exception in the script is raised. Records what the mock vehicle did at each poll."""

    def __init__(self, script: Sequence[Conditions | Exception], mock: MockAutopilot | None = None):
        self.script, self.mock = list(script), mock
        self.calls: list[tuple[float, float]] = []
        self.uploads_seen: list[int] = []
        self.armed_seen: list[bool] = []

    async def conditions(self, lat: float, lon: float) -> Conditions:
        self.calls.append((lat, lon))
        if self.mock is not None:
            self.uploads_seen.append(len(self.mock.log.missions))
            self.armed_seen.append(self.mock.flight.armed)
        item = self.script[min(len(self.calls), len(self.script)) - 1]
        if isinstance(item, Exception):
            raise item
        return item


class StatusLog(InMemoryStore):
    """An in-memory store that keeps every status saved, in order."""

    def __init__(self) -> None:
        super().__init__()
        self.statuses: list[Status] = []

    def save(self, state: DispatchState) -> None:
        if not self.statuses or self.statuses[-1] != state.status:
            self.statuses.append(state.status)
        super().save(state)


@pytest.fixture
def two_sorties(paper_plan: MissionPlan) -> MissionPlan:
    """The paper plan's first two sorties (I -> I, I -> III)."""
    return replace(paper_plan, name="paper20 first two", sorties=paper_plan.sorties[:2])


@pytest.fixture
def mock(two_sorties: MissionPlan) -> Iterator[MockAutopilot]:
    h = two_sorties.sorties[0].from_hangar
    m = start_mock((h.lat_deg, h.lon_deg, h.elevation_m), two_sorties)
    try:
        yield m
    finally:
        m.stop()


def gated(plan: MissionPlan, mock: MockAutopilot, store: InMemoryStore, **kw: Any) -> Dispatcher:
    """A dispatcher on the mock with a quick hangar, polling the weather every 50 ms."""
    kw = {"weather_poll_s": 0.05, "weather_timeout_s": 30.0, "weather_limits": LIMITS, **kw}
    return Dispatcher(plan, url_of(mock), store, SimulatedHangar(0.1), flight_timeout_s=60.0, **kw)


def kinds(store: InMemoryStore) -> list[tuple[str, int | None]]:
    return [(e.kind, e.sortie) for e in store.events]


def test_gusts_hold_the_first_sortie_on_the_ground_until_they_ease(
    two_sorties: MissionPlan, mock: MockAutopilot
) -> None:
    """Gusts for three polls: the dispatch is stored HELD with a "weather hold" event naming the gusts,
    nothing is uploaded while held; then calm: RUNNING again, "weather cleared", and both sorties fly to
    done (the second one checked too, and let go at once)."""
    store = StatusLog()
    source = ScriptedWeather([GUSTY, GUSTY, GUSTY, CALM], mock)
    held_statuses: list[Status | None] = []

    def on_event(event: DispatchEvent) -> None:
        if event.kind == "weather hold":
            held_statuses.append(None if store.state is None else store.state.status)

    d = gated(two_sorties, mock, store, weather=source, on_event=on_event)
    state = asyncio.run(d.run())
    assert state.status == Status.DONE, state.error
    assert state.steps == [Step.DONE, Step.DONE]
    assert store.statuses == [Status.RUNNING, Status.HELD, Status.RUNNING, Status.DONE]
    assert held_statuses == [Status.HELD]
    hold = next(e for e in store.events if e.kind == "weather hold")
    assert hold.sortie == 1 and hold.detail["reason"] == "gusts 14.2 m/s above the 12.0 m/s limit"
    assert hold.detail["hangar"] == "I" and hold.detail["gusts_mps"] == 14.2
    cleared = next(e for e in store.events if e.kind == "weather cleared")
    assert cleared.sortie == 1 and cleared.detail["held_s"] > 0 and cleared.detail["gusts_mps"] == 5.0
    order = kinds(store)
    assert (
        order.index(("weather hold", 1)) < order.index(("weather cleared", 1)) < order.index(("uploaded", 1))
    )
    assert order.index(("landed", 1)) < order.index(("weather ok", 2)) < order.index(("uploaded", 2))
    assert source.uploads_seen == [0, 0, 0, 0, 1]  # four polls before sortie 1, one before sortie 2
    assert not any(source.armed_seen)  # asked only with the vehicle on the ground
    h1, h2 = (s.from_hangar for s in two_sorties.sorties)
    assert source.calls[0] == (h1.lat_deg, h1.lon_deg) and source.calls[-1] == (h2.lat_deg, h2.lon_deg)
    assert len(mock.log.missions) == 2


def test_weather_that_never_clears_fails_after_the_timeout_and_can_be_resumed(
    two_sorties: MissionPlan, mock: MockAutopilot
) -> None:
    """Gusts throughout: the dispatch fails after `weather_timeout_s` with the reason, nothing uploaded;
    resumed later in calm weather, it flies both sorties to done."""
    store = StatusLog()
    started = time.monotonic()
    d = gated(two_sorties, mock, store, weather=ScriptedWeather([GUSTY]), weather_timeout_s=0.5)
    state = asyncio.run(d.run())
    assert 0.5 <= time.monotonic() - started < 15
    assert state.status == Status.FAILED
    assert state.error is not None
    assert state.error.startswith("sortie 1: held ")
    assert "at hangar 'I' for weather (gusts 14.2 m/s above the 12.0 m/s limit) and gave up" in state.error
    assert state.steps == [Step.PENDING, Step.PENDING]
    assert store.statuses == [Status.RUNNING, Status.HELD, Status.FAILED]
    assert not any(kind == "uploaded" for kind, _ in kinds(store))
    assert mock.log.missions == []

    again = asyncio.run(gated(two_sorties, mock, store, weather=ScriptedWeather([CALM])).run())
    assert again.status == Status.DONE, again.error
    assert ("dispatch resumed", 1) in kinds(store)
    assert len(mock.log.missions) == 2


def test_an_abort_while_held_ends_the_dispatch_aborted_without_flying(
    two_sorties: MissionPlan, mock: MockAutopilot
) -> None:
    """request_abort during a hold (with a long poll) ends the dispatch aborted at once: nothing uploaded."""
    store = StatusLog()
    source = ScriptedWeather([GUSTY])
    d = gated(two_sorties, mock, store, weather=source, weather_poll_s=30.0, weather_timeout_s=600.0)
    d.on_event = lambda e: d.request_abort() if e.kind == "weather hold" else None
    started = time.monotonic()
    state = asyncio.run(d.run())
    assert time.monotonic() - started < 15
    assert state.status == Status.ABORTED
    assert store.statuses == [Status.RUNNING, Status.HELD, Status.ABORTED]
    assert [k for k, _ in kinds(store)][-2:] == ["weather hold", "dispatch aborted"]
    assert len(source.calls) == 1
    assert mock.log.missions == []


def test_unknown_weather_holds_like_bad_weather(two_sorties: MissionPlan, mock: MockAutopilot) -> None:
    """A source that cannot tell the weather holds the sortie ("weather unknown: …") until it can."""
    store = InMemoryStore()
    one = replace(two_sorties, sorties=two_sorties.sorties[:1])
    source = ScriptedWeather([WeatherUnavailable("no forecast for 12:00Z"), CALM])
    state = asyncio.run(gated(one, mock, store, weather=source).run())
    assert state.status == Status.DONE, state.error
    hold = next(e for e in store.events if e.kind == "weather hold")
    assert hold.detail == {"hangar": "I", "reason": "weather unknown: no forecast for 12:00Z"}
    assert [k for k, _ in kinds(store)].count("weather cleared") == 1


def test_without_a_weather_source_there_is_no_gate(two_sorties: MissionPlan) -> None:
    """The default Dispatcher has no weather source; its poll and timeout are validated."""
    d = Dispatcher(two_sorties, "udpout://127.0.0.1:9", InMemoryStore(), SimulatedHangar())
    assert d.weather is None and d.weather_limits == WeatherLimits()
    with pytest.raises(ValueError, match="weather_poll_s"):
        Dispatcher(two_sorties, "udpout://127.0.0.1:9", InMemoryStore(), SimulatedHangar(), weather_poll_s=0)
