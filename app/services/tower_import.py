"""Parse a tower file (CSV or GeoJSON) into validated `TowerCreate`s, every bad row named.

CSV needs `lat` and `lon` columns; `number` (or `seq`) orders the towers along the line, `name`,
`external_id` (or `osm_node_id`), `ground_elevation_m`, `height_m` and `inspect_s` are optional. GeoJSON is a
FeatureCollection of Points (`[lon, lat]` or `[lon, lat, ground elevation]`) with those keys as properties.
Without a number, towers are numbered in file order after the line's highest number. A row that gives
`ground_elevation_m` marks it as from the import (`ground_elevation_source` "import"), which a later
terrain (DEM) import keeps."""

from __future__ import annotations

import csv
import io
import json
from typing import Any, Literal

from pydantic import ValidationError

from app.errors import InvalidInput
from app.schemas.line import TowerCreate, TowerImported

ImportFormat = Literal["csv", "geojson"]
MAX_TOWERS = 100_000
ALIASES = {"seq": "number", "osm_node_id": "external_id", "elevation_m": "ground_elevation_m"}
FIELDS = {"number", "name", "external_id", "lat", "lon", "ground_elevation_m", "height_m", "inspect_s"}


def guess_format(filename: str | None, content_type: str | None) -> ImportFormat:
    name = (filename or "").lower()
    if name.endswith(".csv") or (content_type or "").startswith("text/csv"):
        return "csv"
    if name.endswith((".geojson", ".json")) or "json" in (content_type or ""):
        return "geojson"
    raise InvalidInput("file: say format=csv or format=geojson, or name the file *.csv or *.geojson", "file")


def parse_towers(raw: bytes, fmt: ImportFormat, line_id: int, first_number: int) -> list[TowerCreate]:
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InvalidInput(f"file: not UTF-8 text ({exc.reason} at byte {exc.start})", "file") from None
    rows = _csv_rows(text) if fmt == "csv" else _geojson_rows(text)
    if not rows:
        raise InvalidInput("file: no towers in it", "file")
    if len(rows) > MAX_TOWERS:
        raise InvalidInput(f"file: {len(rows)} towers, at most {MAX_TOWERS} in one import", "file")
    problems: list[str] = []
    towers: list[TowerCreate] = []
    for k, (where, row) in enumerate(rows):
        fields = {ALIASES.get(key, key): value for key, value in row.items() if value not in ("", None)}
        unknown = sorted(set(fields) - FIELDS)
        if unknown:
            problems.append(f"{where}: unknown field(s) {', '.join(unknown)}")
            continue
        for key in ("name", "external_id"):
            if isinstance(fields.get(key), int | float) and not isinstance(fields[key], bool):
                fields[key] = str(fields[key])
        fields.setdefault("number", first_number + k)
        try:
            towers.append(TowerImported.model_validate({**fields, "line_id": line_id}))
        except ValidationError as exc:
            for e in exc.errors():
                field = ".".join(str(p) for p in e["loc"])
                problems.append(f"{where}: {field}: {e['msg']}")
    seen: dict[int, int] = {}
    for k, t in enumerate(towers):
        if t.number in seen:
            problems.append(f"tower number {t.number} appears twice (rows {seen[t.number] + 1} and {k + 1})")
        seen[t.number] = k
    if problems:
        shown = problems[:50]
        raise InvalidInput(f"file: {len(problems)} problem(s): " + "; ".join(shown[:5]), "file", shown)
    return towers


def csv_rows(text: str) -> tuple[list[str], list[tuple[int, dict[str, str]]]]:
    """The header and the rows (with the line each starts on) of a CSV text, cells stripped; a broken
    quote, a cell over the csv module's size limit, a repeated column or a row with more values than the
    header is refused, naming its line."""
    reader = csv.reader(io.StringIO(text), strict=True)
    header: list[str] = []
    rows: list[tuple[int, dict[str, str]]] = []
    start = 1
    try:
        for values in reader:
            if not header:
                header = [h.strip() for h in values]
                repeated = sorted({h for h in header if h and header.count(h) > 1})
                if repeated:
                    raise InvalidInput(
                        f"file: line {start}: column(s) {', '.join(repeated)} repeated", "file"
                    )
            elif len(values) > len(header):
                raise InvalidInput(f"file: line {start}: more values than header columns", "file")
            elif any(v.strip() for v in values):
                cells = [v.strip() for v in values] + [""] * (len(header) - len(values))
                rows.append((start, dict(zip(header, cells, strict=True))))
            start = reader.line_num + 1
    except csv.Error as exc:
        raise InvalidInput(f"file: line {reader.line_num}: not valid CSV ({exc})", "file") from None
    return header, rows


def _csv_rows(text: str) -> list[tuple[str, dict[str, Any]]]:
    header, rows = csv_rows(text)
    missing = {"lat", "lon"} - set(header)
    if missing:
        raise InvalidInput(f"file: CSV header lacks {', '.join(sorted(missing))} (got {header})", "file")
    return [(f"line {k}", row) for k, row in rows]


def _geojson_rows(text: str) -> list[tuple[str, dict[str, Any]]]:
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InvalidInput(f"file: not JSON: {exc.msg} at line {exc.lineno}", "file") from None
    except RecursionError:
        raise InvalidInput("file: JSON nested too deeply", "file") from None
    except ValueError as exc:  # an integer of more digits than Python converts (sys.int_info)
        raise InvalidInput(f"file: not JSON this service reads: {exc}", "file") from None
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        raise InvalidInput("file: a GeoJSON FeatureCollection is needed", "file")
    features = doc.get("features")
    if not isinstance(features, list):
        raise InvalidInput("file: features must be a list", "file")
    rows = []
    for k, feature in enumerate(features):
        where = f"feature {k}"
        geometry = feature.get("geometry") if isinstance(feature, dict) else None
        if not isinstance(geometry, dict) or geometry.get("type") != "Point":
            raise InvalidInput(f"file: {where}: geometry must be a Point", "file")
        coords = geometry.get("coordinates")
        if not isinstance(coords, list) or len(coords) not in (2, 3):
            raise InvalidInput(
                f"file: {where}: coordinates must be [lon, lat] or [lon, lat, elevation]", "file"
            )
        props = feature.get("properties") or {}
        if not isinstance(props, dict):
            raise InvalidInput(f"file: {where}: properties must be an object", "file")
        row = {**props, "lon": coords[0], "lat": coords[1]}
        if len(coords) == 3:
            row.setdefault("ground_elevation_m", coords[2])
        rows.append((where, row))
    return rows
