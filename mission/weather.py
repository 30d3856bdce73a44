"""The weather gate of a dispatch: may a sortie take off in these conditions?

Pure logic, no I/O: `hold_reason(conditions, limits)` says why not (or None: fly). The `Dispatcher` asks
a `WeatherSource` for the `Conditions` at the departure hangar before each sortie it has not uploaded
yet, and holds the sortie on the ground while `hold_reason` gives one. The service's source reads a
forecast (`app.weather`); `Conditions` has the fields of app's `Weather`, defined here so that `mission`
does not import `app`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any, Protocol


class WeatherUnavailable(Exception):
    """A `WeatherSource` cannot tell the conditions (no forecast for now, the provider unreachable): the
    dispatch holds as it would for bad weather, since nobody knows the weather is fit to fly."""


def _check(what: str, value: float, low: float, high: float = math.inf) -> None:
    if not (isinstance(value, int | float) and not math.isnan(value) and low <= value <= high):
        bounds = f"in [{low:g}, {high:g}]" if math.isfinite(high) else f">= {low:g}"
        raise ValueError(f"{what} must be a number {bounds}, got {value!r}")


@dataclass(frozen=True)
class Conditions:
    """The weather at a place for the hour covering `time` (UTC): mean wind 10 m above ground and where
    it blows from (meteorological degrees, 0 = from the north, 90 = from the east), the strongest gust,
    and the precipitation of that hour (mm in the hour, i.e. mm/h)."""

    time: datetime
    wind_speed_mps: float
    wind_from_deg: float
    gusts_mps: float
    precipitation_mm: float

    def __post_init__(self) -> None:
        if self.time.tzinfo is None:
            raise ValueError(f"conditions: time {self.time.isoformat()} has no time zone (UTC expected)")
        object.__setattr__(self, "time", self.time.astimezone(UTC))
        _check("conditions: wind_speed_mps", self.wind_speed_mps, 0.0)
        _check("conditions: wind_from_deg", self.wind_from_deg, 0.0, 360.0)
        _check("conditions: gusts_mps", self.gusts_mps, 0.0)
        _check("conditions: precipitation_mm", self.precipitation_mm, 0.0)
        for name in ("wind_speed_mps", "gusts_mps", "precipitation_mm"):
            if math.isinf(getattr(self, name)):
                raise ValueError(f"conditions: {name} must be finite")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (a dispatch event's detail)."""
        return {
            "time": self.time.isoformat(),
            "wind_speed_mps": round(self.wind_speed_mps, 2),
            "wind_from_deg": round(self.wind_from_deg, 1),
            "gusts_mps": round(self.gusts_mps, 2),
            "precipitation_mm": round(self.precipitation_mm, 2),
        }


@dataclass(frozen=True)
class WeatherLimits:
    """The worst weather a sortie takes off in; a value equal to a limit still flies. The defaults suit
    a small quadrotor (about 2 kg, IP43): mean wind 10 m/s, gusts 15 m/s, precipitation 0.5 mm/h (drizzle).
    `math.inf` switches a limit off."""

    max_wind_mps: float = 10.0
    max_gust_mps: float = 15.0
    max_precipitation_mm_h: float = 0.5

    def __post_init__(self) -> None:
        for name in ("max_wind_mps", "max_gust_mps"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and value > 0):
                raise ValueError(f"weather limits: {name} must be > 0, got {value!r}")
        _check("weather limits: max_precipitation_mm_h", self.max_precipitation_mm_h, 0.0)


def _above(what: str, value: float, limit: float, unit: str) -> str:
    """'gusts 14.2 m/s above the 12.0 m/s limit', with a second decimal when one would not tell them apart."""
    digits = 1 if f"{value:.1f}" != f"{limit:.1f}" else 2
    return f"{what} {value:.{digits}f} {unit} above the {limit:.{digits}f} {unit} limit"


def hold_reason(conditions: Conditions, limits: WeatherLimits) -> str | None:
    """Why a sortie must not take off in `conditions` ("gusts 14.2 m/s above the 12.0 m/s limit"; several
    reasons joined by "; "), or None when every value is within its limit."""
    c, lim = conditions, limits
    reasons = []
    if c.wind_speed_mps > lim.max_wind_mps:
        reasons.append(_above("wind", c.wind_speed_mps, lim.max_wind_mps, "m/s"))
    if c.gusts_mps > lim.max_gust_mps:
        reasons.append(_above("gusts", c.gusts_mps, lim.max_gust_mps, "m/s"))
    if c.precipitation_mm > lim.max_precipitation_mm_h:
        reasons.append(_above("precipitation", c.precipitation_mm, lim.max_precipitation_mm_h, "mm/h"))
    return "; ".join(reasons) or None


class WeatherSource(Protocol):
    """Where a `Dispatcher` learns the weather: the conditions now at (lat, lon). Raises
    `WeatherUnavailable` when it cannot tell (the dispatch then holds)."""

    async def conditions(self, lat: float, lon: float) -> Conditions: ...
