"""Weather providers at the edge: Open-Meteo's recorded answers parsed (units converted), served through
httpx.MockTransport (never the network), malformed answers and files refused with clear messages, the
operator's file and CSV input, forecast lookup, the dispatcher's cached source, the settings, and a
dispatch held through the API."""

from __future__ import annotations

import asyncio
import json
import shutil
import time
from collections.abc import Callable
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient
from pydantic import ValidationError

from app.main import create_app
from app.settings import Settings
from app.weather import (
    CSV_COLUMNS,
    HOURLY,
    FileProvider,
    Forecast,
    ForecastSource,
    OpenMeteoProvider,
    Weather,
    WeatherError,
    make_provider,
    parse_csv,
    parse_open_meteo,
    read_forecast,
)
from mission.mock.autopilot import MockAutopilot
from mission.plan import UavProfile
from mission.weather import Conditions, WeatherUnavailable
from tests.app.conftest import Api, make_keys, service_settings, small_line
from tests.app.solvers import sortie_per_tower
from tests.app.test_plans import post_plan, wait_for

DATA = Path(__file__).parent / "data"
RECORDED = DATA / "open_meteo_linares.json"  # wind_speed_unit=ms&timezone=UTC, Linares B1, 14 March 2025
RECORDED_KMH = DATA / "open_meteo_linares_kmh.json"  # the same request without wind_speed_unit (km/h)
LINARES_B1 = (38.13938122615778, -3.17298200110402)
DAY = datetime(2025, 3, 14, tzinfo=UTC)


def recorded(path: Path = RECORDED) -> dict[str, Any]:
    return dict(json.loads(path.read_text(encoding="utf-8")))


def at(hour: float) -> datetime:
    return DAY + timedelta(hours=hour)


# --- parsing Open-Meteo --------------------------------------------------------------------------


def test_a_recorded_open_meteo_answer_is_parsed_in_utc_and_m_s() -> None:
    """The recorded answer gives 24 hourly records in UTC with its values; the point it is for is kept."""
    f = parse_open_meteo(recorded())
    assert len(f.hours) == 24 and f.start == DAY and f.end == DAY + timedelta(days=1)
    assert all(h.time.tzinfo == UTC for h in f.hours)
    assert (f.latitude, f.longitude) == (38.125, -3.1875)
    w = f.at(at(14.5))
    assert w == Weather(at(14), 9.1, 223.0, 14.2, 1.4)


def test_km_h_are_converted_to_m_s() -> None:
    """Open-Meteo's default km/h (hourly_units says so) become m/s: the same hours as the m/s answer."""
    ms, kmh = parse_open_meteo(recorded()), parse_open_meteo(recorded(RECORDED_KMH))
    for a, b in zip(ms.hours, kmh.hours, strict=True):
        assert a.time == b.time and a.wind_from_deg == b.wind_from_deg
        assert b.wind_speed_mps == pytest.approx(a.wind_speed_mps, abs=0.03)
        assert b.gusts_mps == pytest.approx(a.gusts_mps, abs=0.03)
        assert b.precipitation_mm == a.precipitation_mm


def test_knots_inches_unix_times_and_a_utc_offset_are_understood() -> None:
    """Other units Open-Meteo offers (kn, inch, unixtime) and local times with utc_offset_seconds."""
    data = recorded()
    data["hourly_units"] |= {"wind_speed_10m": "kn", "wind_gusts_10m": "kn", "precipitation": "inch"}
    data["hourly"] |= {"wind_speed_10m": [10.0] * 24, "wind_gusts_10m": [20.0] * 24}
    data["hourly"]["precipitation"] = [0.1] * 24
    w = parse_open_meteo(data).hours[0]
    assert w.wind_speed_mps == pytest.approx(5.144, abs=1e-3) and w.gusts_mps == pytest.approx(
        10.289, abs=1e-3
    )
    assert w.precipitation_mm == pytest.approx(2.54)
    unix = recorded()
    unix["hourly_units"]["time"] = "unixtime"
    unix["hourly"]["time"] = [int(at(h).timestamp()) for h in range(24)]
    assert parse_open_meteo(unix) == parse_open_meteo(recorded())
    local = recorded()
    local["utc_offset_seconds"] = 3600  # Europe/Madrid in winter: 01:00 local is 00:00 UTC
    local["hourly"]["time"] = [(at(h) + timedelta(hours=1)).strftime("%Y-%m-%dT%H:%M") for h in range(24)]
    assert parse_open_meteo(local).hours == parse_open_meteo(recorded()).hours


def test_hours_with_null_values_are_left_out() -> None:
    """An hour Open-Meteo has no value for (null) is missing: asking for it says so."""
    data = recorded()
    data["hourly"]["wind_gusts_10m"][3] = None
    f = parse_open_meteo(data)
    assert len(f.hours) == 23
    with pytest.raises(WeatherError, match="no forecast for 2025-03-14T03:30Z: that hour has no values"):
        f.at(at(3.5))
    assert f.at(at(4)).time == at(4)


def _set(path: str, value: Any) -> Callable[[dict[str, Any]], None]:
    def change(data: dict[str, Any]) -> None:
        *parents, last = path.split(".")
        target = data
        for p in parents:
            target = target[p]
        if value is KeyError:
            del target[last]
        else:
            target[last] = value

    return change


def _item(key: str, index: int, value: Any) -> Callable[[dict[str, Any]], None]:
    def change(data: dict[str, Any]) -> None:
        data["hourly"][key][index] = value

    return change


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (_set("hourly", KeyError), "no 'hourly' object"),
        (_set("hourly_units", KeyError), "no 'hourly_units' object"),
        (_set("hourly.wind_gusts_10m", KeyError), "hourly.wind_gusts_10m is missing"),
        (_set("hourly.time", []), "hourly.time is missing or empty"),
        (_set("hourly.precipitation", [0.0] * 23), "hourly.precipitation has 23 values for 24 times"),
        (_set("hourly_units.wind_speed_10m", "furlong/fortnight"), "hourly_units.wind_speed_10m is 'furlong"),
        (_set("hourly_units.precipitation", KeyError), "hourly_units.precipitation is None"),
        (_set("hourly_units.wind_direction_10m", "rad"), "hourly_units.wind_direction_10m is 'rad'"),
        (_set("utc_offset_seconds", "CET"), "utc_offset_seconds is 'CET'"),
        (_item("wind_speed_10m", 5, "calm"), r"hourly.wind_speed_10m\[5\] is 'calm', not a number"),
        (_item("wind_gusts_10m", 2, -3.0), r"2025-03-14T02:00Z \(hourly\[2\]\): gusts_mps must be"),
        (_item("wind_direction_10m", 0, 400), r"hourly\[0\]\): wind_from_deg must be in \[0, 360\]"),
        (_item("time", 7, "yesterday"), r"hourly.time\[7\] is 'yesterday', not an ISO 8601 time"),
        (_item("time", 7, "2025-03-14T05:00"), "hours must be in time order"),
    ],
)
def test_a_malformed_answer_is_a_weather_error_naming_the_item(
    change: Callable[[dict[str, Any]], None], message: str
) -> None:
    """Each broken part of an answer is refused with a message that names it."""
    data = recorded()
    change(data)
    with pytest.raises(WeatherError, match=message):
        parse_open_meteo(data, "Open-Meteo (38.1394, -3.1730)")


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ([], "expected a JSON object, got list"),
        ({"error": True, "reason": "Latitude must be in range of -90 to 90°."}, "Latitude must be in range"),
        (
            {"hourly": {"time": ["2025-03-14T00:00"]}, "hourly_units": {}} | {"x": 1},
            "wind_speed_10m is missing",
        ),
    ],
)
def test_not_a_forecast_at_all_is_refused(data: Any, message: str) -> None:
    """Another JSON value, an Open-Meteo error object, a forecast without the variables asked for."""
    with pytest.raises(WeatherError, match=message):
        parse_open_meteo(data)


# --- forecast lookup -----------------------------------------------------------------------------


def test_a_time_outside_the_forecast_is_a_clear_error() -> None:
    """Before the first hour or from the end of the last one: the error says what the forecast covers."""
    f = parse_open_meteo(recorded())
    assert f.at(at(23.99)).time == at(23)
    covers = "it covers 2025-03-14T00:00Z to 2025-03-15T00:00Z"
    with pytest.raises(WeatherError, match=f"no forecast for 2025-03-15T00:00Z: {covers}"):
        f.at(at(24))
    with pytest.raises(WeatherError, match=f"no forecast for 2025-03-13T23:59Z: {covers}"):
        f.at(at(-1 / 60))
    with pytest.raises(ValueError, match="no time zone"):
        f.at(datetime(2025, 3, 14, 12))


def test_a_window_keeps_the_hours_it_overlaps() -> None:
    """`window(start, hours)` keeps the hours overlapping it and needs the one covering `start`."""
    f = parse_open_meteo(recorded())
    w = f.window(at(10.5), 3)
    assert [h.time for h in w.hours] == [at(10), at(11), at(12), at(13)]
    assert len(f.window(at(20), 24).hours) == 4
    with pytest.raises(WeatherError, match="no forecast for 2025-03-15T01:00Z"):
        f.window(at(25), 2)


# --- Open-Meteo over (mocked) HTTP ---------------------------------------------------------------


def _serving(
    answer: Callable[[httpx.Request], httpx.Response],
) -> tuple[OpenMeteoProvider, list[httpx.Request]]:
    requests: list[httpx.Request] = []

    def handler(request: httpx.Request) -> httpx.Response:
        requests.append(request)
        return answer(request)

    return OpenMeteoProvider(transport=httpx.MockTransport(handler)), requests


def test_the_provider_asks_open_meteo_for_hourly_wind_gusts_and_precipitation_in_m_s_and_utc() -> None:
    """The request names the four hourly variables, m/s, UTC and the hours; the recorded answer comes
    back as the forecast of the window asked for."""
    provider, requests = _serving(lambda r: httpx.Response(200, json=recorded()))
    f = provider.forecast(*LINARES_B1, at(9.25), 6)
    (request,) = requests
    assert request.url.host == "api.open-meteo.com" and request.url.path == "/v1/forecast"
    q = request.url.params
    assert q["hourly"] == "wind_speed_10m,wind_direction_10m,wind_gusts_10m,precipitation"
    assert q["wind_speed_unit"] == "ms" and q["timezone"] == "UTC" and q["precipitation_unit"] == "mm"
    assert (q["latitude"], q["longitude"]) == ("38.13938", "-3.17298")
    assert (q["start_hour"], q["end_hour"]) == ("2025-03-14T09:00", "2025-03-14T15:00")  # inclusive
    assert [h.time for h in f.hours] == [at(h) for h in range(9, 16)]  # the hours overlapping 09:15-15:15
    provider.forecast(*LINARES_B1, at(9), 6)
    assert (requests[1].url.params["start_hour"], requests[1].url.params["end_hour"]) == (
        "2025-03-14T09:00",
        "2025-03-14T14:00",
    )
    assert f.at(at(14)).gusts_mps == 14.2 and f.source == "Open-Meteo (38.1394, -3.1730)"


def test_an_open_meteo_error_answer_is_a_weather_error_with_its_reason() -> None:
    """HTTP 400 with Open-Meteo's {"error": true, "reason": …}: the reason is in the message."""
    reason = "Cannot initialize WeatherVariable from invalid String value wind_gust_10m."
    provider, _ = _serving(lambda r: httpx.Response(400, json={"error": True, "reason": reason}))
    with pytest.raises(WeatherError, match=r"HTTP 400 from https://api.open-meteo.com/v1/forecast: Cannot"):
        provider.forecast(*LINARES_B1, at(9), 6)


def test_a_server_error_page_or_a_non_json_answer_is_a_weather_error() -> None:
    """A 502 HTML page and a 200 that is not JSON are both refused, quoting what came."""
    provider, _ = _serving(lambda r: httpx.Response(502, text="<html>Bad Gateway</html>"))
    with pytest.raises(WeatherError, match=r"HTTP 502 .*Bad Gateway"):
        provider.forecast(*LINARES_B1, at(9), 6)
    provider, _ = _serving(lambda r: httpx.Response(200, text="rate limited"))
    with pytest.raises(WeatherError, match="not JSON: 'rate limited'"):
        provider.forecast(*LINARES_B1, at(9), 6)


def test_no_network_is_a_weather_error() -> None:
    """A connection that fails (no internet) is a WeatherError saying there was no answer."""

    def refuse(request: httpx.Request) -> httpx.Response:
        raise httpx.ConnectError("[Errno -3] Temporary failure in name resolution", request=request)

    provider, _ = _serving(refuse)
    with pytest.raises(WeatherError, match=r"no answer from https://api.open-meteo.com/v1/forecast: .*name"):
        provider.forecast(*LINARES_B1, at(9), 6)


def test_an_answer_that_does_not_cover_the_start_is_refused() -> None:
    """A forecast of other hours than asked for (e.g. yesterday's) cannot serve the window."""
    provider, _ = _serving(lambda r: httpx.Response(200, json=recorded()))
    with pytest.raises(WeatherError, match="no forecast for 2025-03-16T08:00Z: it covers"):
        provider.forecast(*LINARES_B1, at(56), 6)


# --- files an operator saved ---------------------------------------------------------------------


def test_a_saved_open_meteo_file_is_read(tmp_path: Path) -> None:
    """The JSON Open-Meteo answered, saved to a file, feeds the FileProvider (no network)."""
    path = tmp_path / "forecast.json"
    shutil.copy(RECORDED, path)
    f = FileProvider(path).forecast(*LINARES_B1, at(13), 3)
    assert [h.time for h in f.hours] == [at(13), at(14), at(15)]
    assert f.at(at(15)).gusts_mps == 16.3 and f.source == str(path)


def test_a_file_of_several_locations_gives_the_nearest_and_refuses_a_far_one(tmp_path: Path) -> None:
    """Open-Meteo's list answer (several coordinates): the nearest location; none within 50 km: refused."""
    near, far = recorded(), recorded()
    far |= {"latitude": 40.4, "longitude": -3.7}
    far["hourly"]["wind_gusts_10m"] = [30.0] * 24
    path = tmp_path / "line.json"
    path.write_text(json.dumps([far, near]), encoding="utf-8")
    f = read_forecast(path, *LINARES_B1)
    assert f.source == f"{path} [1]" and f.at(at(14)).gusts_mps == 14.2
    assert read_forecast(path, 40.41, -3.69).at(at(14)).gusts_mps == 30.0
    with pytest.raises(
        WeatherError, match=r"\[0\]: the forecast is for \(40.4, -3.7\), 289 km from \(43.0000"
    ):
        read_forecast(path, 43.0, -3.7)


def test_a_csv_forecast_is_read(tmp_path: Path) -> None:
    """The small CSV: header in any order, comments and blank lines skipped, times without a zone in UTC."""
    text = (
        "# Linares B1, from the met office's fax\n"
        "time,wind_speed_mps,gusts_mps,wind_from_deg,precipitation_mm\n"
        "2025-03-14T09:00,3.6,7.7,224,0\n"
        "\n"
        "2025-03-14T10:00Z,4.4,9.1,221,0.0\n"
        "2025-03-14T12:00+01:00,5.2,10.4,219,0.2\n"
    )
    path = tmp_path / "forecast.csv"
    path.write_text(text, encoding="utf-8")
    f = FileProvider(path).forecast(*LINARES_B1, at(9.5), 4)
    assert [h.time for h in f.hours] == [at(9), at(10), at(11)]
    assert f.at(at(11.2)) == Weather(at(11), 5.2, 219.0, 10.4, 0.2)
    assert f.latitude is None


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty; expected the header time,wind_speed_mps"),
        ("time,wind,gusts\n", "line 1: the header must be time,wind_speed_mps,wind_from_deg,gusts_mps"),
        (",".join(CSV_COLUMNS) + "\n", "no hourly rows after the header"),
        (",".join(CSV_COLUMNS) + "\n2025-03-14T09:00,3,200,5\n", "line 2: 4 values for the 5 columns"),
        (",".join(CSV_COLUMNS) + "\nnoon,3,200,5,0\n", "line 2: time 'noon' is not an ISO 8601 time"),
        (
            ",".join(CSV_COLUMNS) + "\n2025-03-14T09:00,3,200,n/a,0\n",
            "line 2: gusts_mps 'n/a' is not a number",
        ),
        (",".join(CSV_COLUMNS) + "\n2025-03-14T09:00,3,200,5,-1\n", "line 2: precipitation_mm must be"),
        (",".join(CSV_COLUMNS) + "\n2025-03-14T09:00,nan,200,5,0\n", "line 2: wind_speed_mps must be"),
        (
            ",".join(CSV_COLUMNS) + "\n2025-03-14T10:00,3,200,5,0\n2025-03-14T09:00,3,200,5,0\n",
            "hours must be in time order",
        ),
    ],
)
def test_a_malformed_csv_is_refused_naming_the_line(text: str, message: str) -> None:
    """Header, column count, times, numbers and order are checked, each error with its line."""
    with pytest.raises(WeatherError, match=message):
        parse_csv(text, "forecast.csv")


def test_a_broken_or_missing_file_is_a_weather_error(tmp_path: Path) -> None:
    """Invalid JSON is refused with the file's name; a missing file already when the provider is made."""
    path = tmp_path / "forecast.json"
    path.write_text('{"latitude": 38.1, "hourly": {', encoding="utf-8")
    with pytest.raises(WeatherError, match=f"{path}: not valid JSON"):
        FileProvider(path).forecast(*LINARES_B1, at(9), 3)
    with pytest.raises(WeatherError, match=r"the weather file .*missing\.json does not exist"):
        FileProvider(tmp_path / "missing.json")


# --- settings --------------------------------------------------------------------------------------


def test_settings_default_to_no_weather_gate_and_refuse_a_file_provider_without_a_file(
    tmp_path: Path,
) -> None:
    """By default there is no provider; "file" needs TOWERPATROL_WEATHER_FILE; the service refuses to
    start with a weather file that does not exist."""
    s = Settings(database_url="sqlite://")
    assert s.weather_provider == "none" and make_provider(s.weather_provider) is None
    assert (s.weather_max_wind_mps, s.weather_max_gust_mps, s.weather_max_precipitation_mm_h) == (10, 15, 0.5)
    with pytest.raises(
        ValidationError, match="TOWERPATROL_WEATHER_PROVIDER=file needs TOWERPATROL_WEATHER_FILE"
    ):
        Settings(database_url="sqlite://", weather_provider="file")
    with pytest.raises(ValidationError, match="weather_provider"):
        Settings(database_url="sqlite://", weather_provider="metar")  # type: ignore[arg-type]
    missing = Settings(database_url="sqlite://", weather_provider="file", weather_file=tmp_path / "none.csv")
    with pytest.raises(WeatherError, match=r"none\.csv does not exist"):
        create_app(missing)
    assert isinstance(make_provider("open-meteo"), OpenMeteoProvider)


# --- the dispatcher's source ----------------------------------------------------------------------


class CountingProvider:
    """Serves the recorded forecast, counting calls; fails while `down`."""

    def __init__(self) -> None:
        self.calls: list[tuple[float, float, datetime, int]] = []
        self.down = False

    def forecast(self, lat: float, lon: float, start: datetime, hours: int) -> Forecast:
        self.calls.append((lat, lon, start, hours))
        if self.down:
            raise WeatherError("Open-Meteo: no answer")
        return parse_open_meteo(recorded()).window(start, hours)


def test_the_source_fetches_once_an_hour_and_gives_the_conditions_now() -> None:
    """Conditions now from the forecast of the hour; one fetch per place per hour; a failed fetch falls
    back on the kept forecast, and without one the weather is unknown."""
    now = [at(13.25)]
    provider = CountingProvider()
    source = ForecastSource(provider, hours=6, clock=lambda: now[0])

    async def ask() -> Conditions:
        return await source.conditions(*LINARES_B1)

    assert asyncio.run(ask()) == Conditions(at(13), 7.8, 220.0, 13.6, 0.4)
    now[0] = at(13.9)
    assert asyncio.run(ask()).time == at(13)
    now[0] = at(14.1)
    assert asyncio.run(ask()).gusts_mps == 14.2  # the next hour, from the same forecast
    assert provider.calls == [(*LINARES_B1, at(13), 6)]
    now[0] = at(14.3)  # an hour after the fetch: asked again, and down: the kept forecast still covers now
    provider.down = True
    assert asyncio.run(ask()).gusts_mps == 14.2
    assert len(provider.calls) == 2
    now[0] = at(19.5)  # past the kept forecast (13:00 to 19:00) and still down: unknown
    with pytest.raises(WeatherUnavailable, match="no answer"):
        asyncio.run(ask())
    provider.down = False
    assert asyncio.run(ask()).time == at(19)
    asyncio.run(source.conditions(40.4, -3.7))  # another place: its own forecast
    assert len(provider.calls) == 5


# --- a dispatch held through the API ------------------------------------------------------------


def _write_forecast(path: Path, gusts_mps: float) -> None:
    """A CSV forecast around now: wind 4 m/s, gusts as given, dry."""
    hour = datetime.now(UTC).replace(minute=0, second=0, microsecond=0)
    rows = [f"{(hour + timedelta(hours=k)).isoformat()},4.0,230,{gusts_mps},0" for k in range(-2, 6)]
    path.write_text(",".join(CSV_COLUMNS) + "\n" + "\n".join(rows) + "\n", encoding="utf-8")


def _status(api: Api, dispatch_id: int, until: set[str], timeout: float = 60) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        d = dict(api.get(f"/dispatches/{dispatch_id}").json())
        if d["status"] in until:
            return d
        time.sleep(0.05)
    raise AssertionError(f"dispatch {dispatch_id} never reached {until}: {d}")


def test_a_dispatch_is_held_by_a_gusty_forecast_file_and_flies_once_it_eases(
    db_url: str, tmp_path: Path
) -> None:
    """With the file provider, a gusty forecast holds the dispatch ("held", active: the vehicle stays
    busy, a "weather hold" event); a calmer file saved meanwhile lets it fly to done; a second dispatch
    held the same way is aborted without flying."""
    forecast = tmp_path / "forecast.csv"
    _write_forecast(forecast, gusts_mps=18.5)
    settings = service_settings(
        db_url, weather_provider="file", weather_file=forecast, weather_poll_s=0.1, weather_timeout_s=120
    )
    uav = UavProfile(15, 1800, 0.2)
    mock = MockAutopilot("udpin://127.0.0.1:0", (-17.4, -66.149, 0.0), uav, speedup=500, swap_s=30).start()
    try:
        api = Api(TestClient(create_app(settings, solve=sortie_per_tower)), make_keys(db_url))
        with api.client:
            made = small_line(api, towers=2)
            plan_id = post_plan(api, made, start_hangar_id=made["hangar_ids"][0]).json()["id"]
            assert wait_for(api, plan_id, {"done", "failed"})["status"] == "done"
            url = f"udpout://127.0.0.1:{mock.address[1]}"
            body = {"name": "quad 1", "connection_url": url, "uav_profile_id": made["uav_profile_id"]}
            body["home_hangar_id"] = made["hangar_ids"][0]
            vehicle_id = api.post("/vehicles", "dispatcher", json=body).json()["id"]
            flight = {"plan_id": plan_id, "vehicle_id": vehicle_id}
            dispatch_id = api.post("/dispatches", "dispatcher", json=flight).json()["id"]

            held = _status(api, dispatch_id, {"held", "done", "failed", "aborted"})
            assert held["status"] == "held", held
            assert api.get("/dispatches", params={"status": "held"}).json()["count"] == 1
            assert api.post("/dispatches", "dispatcher", json=flight).status_code == 409  # vehicle busy
            events = api.get(f"/dispatches/{dispatch_id}/events").json()["data"]
            hold = next(e for e in events if e["kind"] == "weather hold")
            assert hold["detail"]["reason"] == "gusts 18.5 m/s above the 15.0 m/s limit"
            assert mock.log.missions == []

            _write_forecast(forecast, gusts_mps=6.0)
            done = _status(api, dispatch_id, {"done", "failed", "aborted"})
            assert done["status"] == "done", done["error"]
            kinds = [e["kind"] for e in api.get(f"/dispatches/{dispatch_id}/events").json()["data"]]
            assert kinds.count("weather cleared") == 1 and kinds.count("weather ok") == 1  # sortie 2
            assert len(mock.log.missions) == 2

            _write_forecast(forecast, gusts_mps=18.5)
            again = api.post("/dispatches", "dispatcher", json=flight).json()["id"]
            assert _status(api, again, {"held", "done", "failed", "aborted"})["status"] == "held"
            assert api.post(f"/dispatches/{again}/abort", "dispatcher").status_code == 202
            assert _status(api, again, {"done", "failed", "aborted"})["status"] == "aborted"
            assert len(mock.log.missions) == 2  # nothing more was flown
    finally:
        mock.stop()


def test_hourly_names_match_the_csv_fields() -> None:
    """The four Open-Meteo variables fill exactly the CSV's value columns (one format, two spellings)."""
    assert sorted(HOURLY.values()) == sorted(CSV_COLUMNS[1:])
