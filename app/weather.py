"""Weather at the edge: hourly forecasts from a provider, for the dispatch's weather gate.

A `WeatherProvider` gives a `Forecast` (hourly `Weather` records, UTC) for a place and a time window.
Two providers: `OpenMeteoProvider` asks Open-Meteo's forecast API (https://open-meteo.com, no key
needed), and `FileProvider` reads a forecast an operator saved, so a site without internet can still
gate its flights: the JSON Open-Meteo answers (one location, or the list it answers for several), or a
small CSV (`CSV_COLUMNS`). Text is parsed apart from reading it (`parse_open_meteo`, `parse_csv`;
`read_forecast` reads a file). `ForecastSource` is mission's `WeatherSource` over a provider: the
dispatcher asks it for the conditions now at a hangar, and it fetches a forecast once and keeps it for
an hour.

Each record holds Open-Meteo's hourly values at its time: wind speed and direction 10 m above ground at
that time, and the strongest gust and the precipitation of the hour before it (Open-Meteo's convention).
`Forecast.at(t)` takes the record of the hour that began last at or before `t`.
"""

from __future__ import annotations

import asyncio
import bisect
import csv
import json
import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta, timezone
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, Protocol

from mission.geodesy import distance_m
from mission.weather import Conditions, WeatherUnavailable

if TYPE_CHECKING:
    import httpx

log = logging.getLogger(__name__)

OPEN_METEO_URL = "https://api.open-meteo.com/v1/forecast"
HOUR = timedelta(hours=1)
# Open-Meteo's hourly variables and the `Weather` field each one fills.
HOURLY = {
    "wind_speed_10m": "wind_speed_mps",
    "wind_direction_10m": "wind_from_deg",
    "wind_gusts_10m": "gusts_mps",
    "precipitation": "precipitation_mm",
}
CSV_COLUMNS = ("time", "wind_speed_mps", "wind_from_deg", "gusts_mps", "precipitation_mm")
SPEED_UNITS = {"m/s": 1.0, "km/h": 1 / 3.6, "mph": 0.44704, "kn": 1852 / 3600}
PRECIPITATION_UNITS = {"mm": 1.0, "inch": 25.4}
DIRECTION_UNITS = ("°",)


class WeatherError(Exception):
    """No forecast to be had: the provider unreachable or refusing, a malformed answer or file (the
    message names the item at fault), or no forecast for the time asked."""


def _utc(time: datetime, what: str) -> datetime:
    if time.tzinfo is None:
        raise ValueError(f"{what}: {time.isoformat()} has no time zone (UTC expected)")
    return time.astimezone(UTC)


def _iso(time: datetime) -> str:
    return time.strftime("%Y-%m-%dT%H:%MZ")


def _number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


@dataclass(frozen=True)
class Weather:
    """One hour of forecast at a place, from `time` (UTC): mean wind 10 m above ground and where it
    blows from (meteorological degrees: 0 from the north, 90 from the east), the strongest gust, and the
    precipitation of the hour (mm, which is mm/h)."""

    time: datetime
    wind_speed_mps: float
    wind_from_deg: float
    gusts_mps: float
    precipitation_mm: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", _utc(self.time, "weather: time"))
        for name in ("wind_speed_mps", "gusts_mps", "precipitation_mm"):
            value = getattr(self, name)
            if not (_number(value) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if not (_number(self.wind_from_deg) and 0 <= self.wind_from_deg <= 360):
            raise ValueError(f"wind_from_deg must be in [0, 360], got {self.wind_from_deg!r}")

    def conditions(self) -> Conditions:
        """The same values as mission's `Conditions` (what the weather gate reads)."""
        return Conditions(
            self.time, self.wind_speed_mps, self.wind_from_deg, self.gusts_mps, self.precipitation_mm
        )


@dataclass(frozen=True)
class Forecast:
    """Hourly `Weather` records in time order (an hour whose values the provider did not give may be
    missing), where they came from (`source`, for messages) and the point they are for, when known."""

    hours: tuple[Weather, ...]
    source: str = "forecast"
    latitude: float | None = None
    longitude: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "hours", tuple(self.hours))
        if not self.hours:
            raise ValueError(f"{self.source}: a forecast needs at least one hour")
        for a, b in zip(self.hours, self.hours[1:], strict=False):
            if not b.time - a.time >= HOUR:
                raise ValueError(
                    f"{self.source}: hours must be in time order, an hour or more apart: {_iso(a.time)} is "
                    f"followed by {_iso(b.time)}"
                )

    @property
    def start(self) -> datetime:
        return self.hours[0].time

    @property
    def end(self) -> datetime:
        """When the last hour ends."""
        return self.hours[-1].time + HOUR

    def at(self, time: datetime) -> Weather:
        """The hour covering `time` (the record from `time` or the hour before it); WeatherError when the
        forecast does not cover it."""
        t = _utc(time, "forecast time")
        k = bisect.bisect_right([h.time for h in self.hours], t) - 1
        if k >= 0 and t < self.hours[k].time + HOUR:
            return self.hours[k]
        if self.start <= t < self.end:
            raise WeatherError(f"{self.source}: no forecast for {_iso(t)}: that hour has no values")
        raise WeatherError(
            f"{self.source}: no forecast for {_iso(t)}: it covers {_iso(self.start)} to {_iso(self.end)}"
        )

    def window(self, start: datetime, hours: int) -> Forecast:
        """The hours of [start, start + `hours` h) this forecast has; WeatherError unless it covers
        `start`."""
        self.at(start)
        t0 = _utc(start, "forecast start")
        t1 = t0 + hours * HOUR
        kept = tuple(h for h in self.hours if h.time < t1 and h.time + HOUR > t0)
        return Forecast(kept, self.source, self.latitude, self.longitude)


class WeatherProvider(Protocol):
    """Where forecasts come from: the hours of [start, start + `hours` h) at (lat, lon) that the source
    has, at least the one covering `start`; raises WeatherError otherwise."""

    def forecast(self, lat: float, lon: float, start: datetime, hours: int) -> Forecast: ...


# --- parsing ------------------------------------------------------------------------------------


def _open_meteo_time(value: object, fmt: str, offset: timedelta, what: str) -> datetime:
    if fmt == "unixtime":
        if not isinstance(value, int | float) or isinstance(value, bool):
            raise WeatherError(f"{what} is {value!r}, not a Unix time")
        return datetime.fromtimestamp(value, UTC)
    if not isinstance(value, str):
        raise WeatherError(f"{what} is {value!r}, not an ISO 8601 time")
    try:
        t = datetime.fromisoformat(value)
    except ValueError:
        raise WeatherError(f"{what} is {value!r}, not an ISO 8601 time") from None
    if t.tzinfo is None:  # Open-Meteo's times are local to the requested time zone
        t = t.replace(tzinfo=timezone(offset))
    return t.astimezone(UTC)


def _unit(units: dict[str, Any], key: str, known: Sequence[str], source: str) -> str:
    unit = units.get(key)
    if unit not in known:
        raise WeatherError(
            f"{source}: hourly_units.{key} is {unit!r}; expected one of {', '.join(map(repr, known))}"
        )
    return str(unit)


def parse_open_meteo(data: Any, source: str = "Open-Meteo") -> Forecast:
    """The forecast in an Open-Meteo answer (decoded JSON) with the hourly variables of `HOURLY`, in any
    of Open-Meteo's wind and precipitation units (converted to m/s and mm). An hour missing any of the
    four values (null) is left out."""
    if not isinstance(data, dict):
        raise WeatherError(f"{source}: expected a JSON object, got {type(data).__name__}")
    if data.get("error"):
        raise WeatherError(f"{source}: the answer is an error: {data.get('reason', 'no reason given')}")
    hourly, units = data.get("hourly"), data.get("hourly_units")
    if not isinstance(hourly, dict):
        raise WeatherError(f"{source}: no 'hourly' object (ask for hourly={','.join(HOURLY)})")
    if not isinstance(units, dict):
        raise WeatherError(f"{source}: no 'hourly_units' object: the units of the values are unknown")
    offset_s = data.get("utc_offset_seconds", 0)
    if not (_number(offset_s) and abs(offset_s) < 86400):
        raise WeatherError(f"{source}: utc_offset_seconds is {offset_s!r}, not a number of seconds")
    times = hourly.get("time")
    if not isinstance(times, list) or not times:
        raise WeatherError(f"{source}: hourly.time is missing or empty")
    for key in HOURLY:
        values = hourly.get(key)
        if not isinstance(values, list):
            raise WeatherError(f"{source}: hourly.{key} is missing (ask for hourly={','.join(HOURLY)})")
        if len(values) != len(times):
            raise WeatherError(
                f"{source}: hourly.{key} has {len(values)} values for {len(times)} times in hourly.time"
            )
    time_fmt = _unit(units, "time", ("iso8601", "unixtime"), source) if "time" in units else "iso8601"
    speed = SPEED_UNITS[_unit(units, "wind_speed_10m", list(SPEED_UNITS), source)]
    gust = SPEED_UNITS[_unit(units, "wind_gusts_10m", list(SPEED_UNITS), source)]
    _unit(units, "wind_direction_10m", DIRECTION_UNITS, source)
    rain = PRECIPITATION_UNITS[_unit(units, "precipitation", list(PRECIPITATION_UNITS), source)]
    factors = {
        "wind_speed_10m": speed,
        "wind_direction_10m": 1.0,
        "wind_gusts_10m": gust,
        "precipitation": rain,
    }
    offset = timedelta(seconds=offset_s)
    records = []
    for i, raw_time in enumerate(times):
        t = _open_meteo_time(raw_time, time_fmt, offset, f"{source}: hourly.time[{i}]")
        row = {key: hourly[key][i] for key in HOURLY}
        if any(v is None for v in row.values()):
            continue
        for key, v in row.items():
            if not _number(v):
                raise WeatherError(f"{source}: hourly.{key}[{i}] is {v!r}, not a number")
        values = {HOURLY[key]: float(v) * factors[key] for key, v in row.items()}
        try:
            records.append(Weather(t, **values))
        except ValueError as exc:
            raise WeatherError(f"{source}: the hour of {_iso(t)} (hourly[{i}]): {exc}") from None
    if not records:
        raise WeatherError(f"{source}: no hour has all of {', '.join(HOURLY)} (all null)")
    lat: Any = data.get("latitude")
    lon: Any = data.get("longitude")
    placed = _number(lat) and _number(lon)
    try:
        return Forecast(
            tuple(records), source, float(lat) if placed else None, float(lon) if placed else None
        )
    except ValueError as exc:
        raise WeatherError(str(exc)) from None


def parse_csv(text: str, source: str = "CSV") -> Forecast:
    """A forecast from CSV text with the header `time,wind_speed_mps,wind_from_deg,gusts_mps,
    precipitation_mm` (columns in any order) and one row per hour; a time without a zone is UTC. Blank
    lines and lines starting with '#' are skipped."""
    header: list[str] | None = None
    records = []
    for number, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        row = [cell.strip() for cell in next(csv.reader([line]))]
        where = f"{source} line {number}"
        if header is None:
            if sorted(row) != sorted(CSV_COLUMNS):
                raise WeatherError(
                    f"{where}: the header must be {','.join(CSV_COLUMNS)}, got {','.join(row)}"
                )
            header = row
            continue
        if len(row) != len(header):
            raise WeatherError(f"{where}: {len(row)} values for the {len(header)} columns of the header")
        cells = dict(zip(header, row, strict=True))
        try:
            t = datetime.fromisoformat(cells["time"])
        except ValueError:
            raise WeatherError(f"{where}: time {cells['time']!r} is not an ISO 8601 time") from None
        if t.tzinfo is None:
            t = t.replace(tzinfo=UTC)
        values = {}
        for name in CSV_COLUMNS[1:]:
            try:
                values[name] = float(cells[name])
            except ValueError:
                raise WeatherError(f"{where}: {name} {cells[name]!r} is not a number") from None
        try:
            records.append(Weather(t, **values))
        except ValueError as exc:
            raise WeatherError(f"{where}: {exc}") from None
    if header is None:
        raise WeatherError(f"{source}: empty; expected the header {','.join(CSV_COLUMNS)} and hourly rows")
    if not records:
        raise WeatherError(f"{source}: no hourly rows after the header")
    try:
        return Forecast(tuple(records), source)
    except ValueError as exc:
        raise WeatherError(str(exc)) from None


def read_forecast(
    path: Path, lat: float | None = None, lon: float | None = None, max_distance_m: float = 50_000.0
) -> Forecast:
    """The forecast in the file `path`: Open-Meteo's JSON (an object, or the list of them Open-Meteo
    answers for several locations: then the one nearest to (lat, lon)) or CSV (`parse_csv`). A JSON
    forecast for a point more than `max_distance_m` from (lat, lon) is refused: it is for another place."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise WeatherError(f"{path}: cannot read the forecast file: {exc}") from None
    if not text.lstrip().startswith(("{", "[")):
        return parse_csv(text, str(path))
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise WeatherError(f"{path}: not valid JSON: {exc}") from None
    if isinstance(data, list):
        if not data:
            raise WeatherError(f"{path}: an empty list of forecasts")
        forecasts = [parse_open_meteo(d, f"{path} [{i}]") for i, d in enumerate(data)]
    else:
        forecasts = [parse_open_meteo(data, str(path))]
    if lat is None or lon is None:
        return forecasts[0]
    placed = [f for f in forecasts if f.latitude is not None and f.longitude is not None]
    if not placed:
        return forecasts[0]

    def away(f: Forecast) -> float:
        assert f.latitude is not None and f.longitude is not None
        return distance_m(lat, lon, f.latitude, f.longitude)

    nearest = min(placed, key=away)
    if away(nearest) > max_distance_m:
        raise WeatherError(
            f"{nearest.source}: the forecast is for ({nearest.latitude}, {nearest.longitude}), "
            f"{away(nearest) / 1000:.0f} km from ({lat:.4f}, {lon:.4f}), more than "
            f"{max_distance_m / 1000:.0f} km: save one for this place"
        )
    return nearest


# --- providers ----------------------------------------------------------------------------------


class OpenMeteoProvider:
    """Forecasts from Open-Meteo's forecast API (or a server with the same API at `url`, e.g. a
    self-hosted one), in m/s, mm and UTC. `transport` replaces the network (tests: httpx.MockTransport)."""

    def __init__(
        self,
        url: str = OPEN_METEO_URL,
        *,
        timeout_s: float = 10.0,
        transport: httpx.BaseTransport | None = None,
    ):
        try:
            import httpx
        except ImportError:  # pragma: no cover - httpx comes with the service's dependencies
            raise WeatherError("the open-meteo weather provider needs httpx (pip install httpx)") from None
        if not timeout_s > 0:
            raise ValueError(f"timeout_s must be > 0, got {timeout_s}")
        self._httpx = httpx
        self.url, self.timeout_s, self.transport = url, timeout_s, transport

    def params(self, lat: float, lon: float, start: datetime, hours: int) -> dict[str, str]:
        """The query of a forecast request: the hourly values of the hours overlapping [start, start +
        `hours` h)."""
        t0 = _utc(start, "forecast start")
        first = t0.replace(minute=0, second=0, microsecond=0)
        last = (t0 + hours * HOUR - timedelta(microseconds=1)).replace(minute=0, second=0, microsecond=0)
        return {
            "latitude": f"{lat:.5f}",
            "longitude": f"{lon:.5f}",
            "hourly": ",".join(HOURLY),
            "wind_speed_unit": "ms",
            "precipitation_unit": "mm",
            "timezone": "UTC",
            "start_hour": first.strftime("%Y-%m-%dT%H:%M"),
            "end_hour": last.strftime("%Y-%m-%dT%H:%M"),
        }

    def forecast(self, lat: float, lon: float, start: datetime, hours: int) -> Forecast:
        if not hours >= 1:
            raise ValueError(f"hours must be >= 1, got {hours}")
        source = f"Open-Meteo ({lat:.4f}, {lon:.4f})"
        httpx = self._httpx
        try:
            with httpx.Client(transport=self.transport, timeout=self.timeout_s) as client:
                response = client.get(self.url, params=self.params(lat, lon, start, hours))
        except httpx.HTTPError as exc:
            raise WeatherError(f"{source}: no answer from {self.url}: {exc or type(exc).__name__}") from None
        try:
            data = response.json()
        except ValueError:
            data = None
        if response.status_code != 200:
            reason = data.get("reason") if isinstance(data, dict) else None
            raise WeatherError(
                f"{source}: HTTP {response.status_code} from {self.url}: {reason or response.text[:200]}"
            )
        if data is None:
            raise WeatherError(f"{source}: the answer is not JSON: {response.text[:80]!r}")
        return parse_open_meteo(data, source).window(start, hours)


class FileProvider:
    """Forecasts from a file an operator saved (`read_forecast`: Open-Meteo's JSON or CSV), read again
    on every call so a newer file is used at once. The file must exist when the provider is made."""

    def __init__(self, path: Path, max_distance_m: float = 50_000.0):
        if not path.is_file():
            raise WeatherError(f"the weather file {path} does not exist (or is not a file)")
        self.path, self.max_distance_m = path, max_distance_m

    def forecast(self, lat: float, lon: float, start: datetime, hours: int) -> Forecast:
        return read_forecast(self.path, lat, lon, self.max_distance_m).window(start, hours)


def make_provider(
    kind: Literal["none", "open-meteo", "file"], file: Path | None = None, url: str = OPEN_METEO_URL
) -> WeatherProvider | None:
    """The provider the settings name (None: no weather gate); WeatherError for a file provider without
    a file that exists."""
    if kind == "none":
        return None
    if kind == "open-meteo":
        return OpenMeteoProvider(url)
    if file is None:
        raise WeatherError("the file weather provider needs a file (TOWERPATROL_WEATHER_FILE)")
    return FileProvider(file)


# --- the dispatcher's side ----------------------------------------------------------------------


def _now() -> datetime:
    return datetime.now(UTC)


class ForecastSource:
    """mission's `WeatherSource` over a `WeatherProvider`: the conditions now at a place, from a forecast
    of the next `hours` fetched once per place (rounded to about 100 m) and kept `cache_s` seconds or
    while it covers the time. The provider runs in a thread (its I/O blocks). A failed fetch falls back
    on the kept forecast while that covers now; otherwise the dispatcher is told the weather is unknown
    (`WeatherUnavailable`)."""

    def __init__(
        self,
        provider: WeatherProvider,
        *,
        hours: int = 24,
        cache_s: float = 3600.0,
        clock: Callable[[], datetime] = _now,
    ):
        if not hours >= 1 or not cache_s >= 0:
            raise ValueError(f"hours must be >= 1 and cache_s >= 0, got {hours} and {cache_s}")
        self.provider, self.hours, self.cache_s, self.clock = provider, hours, cache_s, clock
        self.fetches = 0
        self._cache: dict[tuple[float, float], tuple[datetime, Forecast]] = {}
        self._lock = asyncio.Lock()

    async def _forecast(self, lat: float, lon: float, now: datetime) -> Forecast:
        key = (round(lat, 3), round(lon, 3))
        kept = self._cache.get(key)
        covers = kept is not None and kept[1].start <= now < kept[1].end
        if kept is not None and covers and (now - kept[0]).total_seconds() < self.cache_s:
            return kept[1]
        start = now.replace(minute=0, second=0, microsecond=0)
        try:
            self.fetches += 1
            forecast = await asyncio.to_thread(self.provider.forecast, lat, lon, start, self.hours)
        except WeatherError as exc:
            if kept is None or not covers:
                raise WeatherUnavailable(str(exc)) from None
            log.warning("weather: %s; using the forecast fetched at %s", exc, kept[0].isoformat())
            return kept[1]
        self._cache[key] = (now, forecast)
        return forecast

    async def conditions(self, lat: float, lon: float) -> Conditions:
        now = _utc(self.clock(), "clock")
        async with self._lock:
            forecast = await self._forecast(lat, lon, now)
        try:
            return forecast.at(now).conditions()
        except WeatherError as exc:
            raise WeatherUnavailable(str(exc)) from None
