"""Tower files: whatever valid towers are written as CSV or GeoJSON are read back unchanged."""

from __future__ import annotations

import csv
import io
import json
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.errors import InvalidInput
from app.services.tower_import import parse_towers

coordinate = st.floats(-89.9, 89.9, allow_nan=False)
names = st.text(st.characters(codec="utf-8", exclude_characters='\x00\r\n,"'), min_size=1, max_size=20).map(
    str.strip
)


@st.composite
def tower_sets(draw: st.DrawFn) -> list[dict[str, Any]]:
    numbers = draw(st.lists(st.integers(0, 10_000), min_size=1, max_size=30, unique=True))
    return [
        {
            "number": n,
            "name": draw(names.filter(bool)),
            "lat": draw(coordinate),
            "lon": draw(coordinate),
            "height_m": draw(st.floats(1, 200, allow_nan=False)),
        }
        for n in numbers
    ]


def _csv(towers: list[dict[str, Any]]) -> bytes:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=["number", "name", "lat", "lon", "height_m"])
    writer.writeheader()
    writer.writerows({k: repr(v) if isinstance(v, float) else v for k, v in t.items()} for t in towers)
    return out.getvalue().encode()


def _geojson(towers: list[dict[str, Any]]) -> bytes:
    features = [
        {
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": [t["lon"], t["lat"]]},
            "properties": {k: v for k, v in t.items() if k not in ("lat", "lon")},
        }
        for t in towers
    ]
    return json.dumps({"type": "FeatureCollection", "features": features}).encode()


@settings(max_examples=40, deadline=None)
@given(towers=tower_sets(), fmt=st.sampled_from(["csv", "geojson"]))
def test_written_towers_read_back_unchanged(towers: list[dict[str, Any]], fmt: str) -> None:
    """Any valid set of towers written as CSV or GeoJSON parses to the same numbers, names and positions."""
    raw = _csv(towers) if fmt == "csv" else _geojson(towers)
    parsed = parse_towers(raw, fmt, line_id=1, first_number=0)  # type: ignore[arg-type]
    got = [
        {"number": t.number, "name": t.name, "lat": t.lat, "lon": t.lon, "height_m": t.height_m}
        for t in parsed
    ]
    assert got == towers


@settings(max_examples=25, deadline=None)
@given(towers=tower_sets(), bad=st.data())
def test_one_bad_latitude_is_named_by_its_line(towers: list[dict[str, Any]], bad: st.DataObject) -> None:
    """A latitude out of range in any CSV row is refused, naming that file line."""
    k = bad.draw(st.integers(0, len(towers) - 1))
    towers[k]["lat"] = 90.5
    with pytest.raises(InvalidInput) as caught:
        parse_towers(_csv(towers), "csv", line_id=1, first_number=0)
    assert any(p.startswith(f"line {k + 2}: lat") for p in caught.value.problems)
