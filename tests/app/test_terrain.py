"""Terrain from a DEM: rasters read and sampled (`app.dem`), imported for a line through the API and the
CLI (stored in the database, elevations set, nothing written on a refusal), and the demo's real line with
its towers' elevations."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rasterio
from affine import Affine
from pyproj import Transformer
from rasterio.io import MemoryFile
from sqlalchemy import select
from typer.testing import CliRunner

from app import db
from app.cli import cli
from app.dem import Dem, DemError, read_raster
from app.models import Hangar, Line, Tower
from app.services import terrain
from app.services.demo import REAL_LINE, load_demo, point_vehicle
from tests.app.conftest import BOTH, SHARED, Api, small_line, wait_dispatch

HGT = SHARED / "data" / "dem" / "N36W119.hgt"
ELEVATION_CSV = SHARED / "data" / "lines" / "santivanez_palca_230kv_elevation.csv"
UTM_19S = "EPSG:32719"
TO_UTM = Transformer.from_crs("EPSG:4326", UTM_19S, always_xy=True)


def geotiff(
    values: np.ndarray, west: float, north: float, res: float, crs: str | None, nodata: float | None = None
) -> bytes:
    """A one-band float32 GeoTIFF, north up, with `values[row, col]` at the cell centres."""
    height, width = values.shape
    with MemoryFile() as mem:
        with mem.open(
            driver="GTiff",
            width=width,
            height=height,
            count=1,
            dtype="float32",
            crs=crs,
            transform=Affine(res, 0.0, west, 0.0, -res, north),
            nodata=nodata,
        ) as ds:
            ds.write(values.astype(np.float32), 1)
        return bytes(mem.read())


def utm(lat: float, lon: float) -> tuple[float, float]:
    x, y = TO_UTM.transform(lon, lat)
    return float(x), float(y)


class Terrain:
    """An analytic landscape in UTM 19S around `small_line`: ground rising 0.05 m per m to the north, a
    ridge (400 m high by default, 40 m wide) across the line between towers 2 and 3, and a 300 m deep
    valley (σ 100 m) 500 m east of tower 2, rastered at 10 m."""

    BASE, SLOPE, VALLEY = 2500.0, 0.05, 300.0

    def __init__(self, ridge_m: float = 400.0) -> None:
        self.RIDGE = ridge_m
        self.tower = [utm(-17.4 + 0.0027 * k, -66.15) for k in range(6)]
        self.y0 = self.tower[0][1]
        self.ridge_y = (self.tower[2][1] + self.tower[3][1]) / 2
        self.valley_latlon = (-17.4 + 0.0027 * 2, -66.15 + 500 / (111_320 * math.cos(math.radians(17.4))))
        self.valley = utm(*self.valley_latlon)

    def z(self, x: np.ndarray | float, y: np.ndarray | float) -> Any:
        rise = self.BASE + self.SLOPE * (np.asarray(y) - self.y0)
        ridge = self.RIDGE * np.exp(-(((np.asarray(y) - self.ridge_y) / 40.0) ** 2))
        r2 = (np.asarray(x) - self.valley[0]) ** 2 + (np.asarray(y) - self.valley[1]) ** 2
        return rise + ridge - self.VALLEY * np.exp(-r2 / (2 * 100.0**2))

    def raster(self, north_of_tower: int | None = None, crs: str | None = UTM_19S) -> bytes:
        """The landscape 1 km around the line; with `north_of_tower`, only up to 100 m past that tower."""
        res = 10.0
        west = self.tower[0][0] - 1000
        south = self.y0 - 1000
        north = (
            (self.tower[north_of_tower][1] + 100) if north_of_tower is not None else self.tower[5][1] + 1000
        )
        cols, rows = 200, math.ceil((north - south) / res)
        xs = west + (np.arange(cols) + 0.5) * res
        ys = north - (np.arange(rows) + 0.5) * res
        return geotiff(self.z(xs[None, :], ys[:, None]), west, north, res, crs)


def _towers(api: Api, line_id: int) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = api.get(f"/towers?line_id={line_id}").json()["data"]
    return sorted(rows, key=lambda t: t["number"])


def _hangars(api: Api, line_id: int) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = api.get(f"/hangars?line_id={line_id}").json()["data"]
    return sorted(rows, key=lambda h: h["id"])


def _upload(api: Api, line_id: int, *files: tuple[str, bytes], query: str = "") -> Any:
    parts = [("files", (name, data, "application/octet-stream")) for name, data in files]
    return api.post(f"/lines/{line_id}/terrain{query}", "dispatcher", files=parts)


def _line_on_grid(api: Api, name: str, points: list[tuple[float, float]], csv_extra: str = "") -> int:
    line = api.post("/lines", "dispatcher", json={"name": name})
    assert line.status_code == 201, line.text
    line_id: int = line.json()["id"]
    rows = "".join(f"{k},{lat},{lon}\n" for k, (lat, lon) in enumerate(points))
    done = api.post(
        f"/lines/{line_id}/towers/import",
        "dispatcher",
        files={"file": ("t.csv", "seq,lat,lon\n" + rows + csv_extra, "text/csv")},
    )
    assert done.status_code == 201, done.text
    return line_id


def test_srtm_tile_samples_like_rasterio() -> None:
    """On the real SRTM tile, read from its file or from its bytes: at cell centres the elevation is
    rasterio's own sample; between them it lies within the four surrounding cells."""
    dem = Dem.from_files([HGT])
    assert dem.rasters[0].crs_string == "EPSG:4326"
    same = Dem([read_raster(HGT.name, HGT.read_bytes())])
    lat = np.array([36.0, 36.25, 36.5, 36.61, 36.9, 37.0])
    lon = np.array([-119.0, -118.9, -118.5, -118.3, -118.01, -118.0])
    with rasterio.open(HGT) as ds:
        expected = np.array([v[0] for v in ds.sample(zip(lon, lat, strict=True))], float)
        grid = ds.read(1).astype(float)
    got = dem.elevations(lat, lon)
    assert np.abs(got - expected).max() < 1.0
    assert np.array_equal(got, same.elevations(lat, lon))
    rng = np.random.default_rng(7)
    lat_r, lon_r = 36.05 + 0.9 * rng.random(50), -118.95 + 0.9 * rng.random(50)
    between = dem.elevations(lat_r, lon_r)
    rows, cols = (37.0 - lat_r) * 1200, (lon_r + 119.0) * 1200
    for z, r, c in zip(between, rows, cols, strict=True):
        cells = grid[int(r) : int(r) + 2, int(c) : int(c) + 2]
        assert cells.min() - 1e-6 <= z <= cells.max() + 1e-6


def test_first_raster_with_data_wins_and_gaps_are_named() -> None:
    """Of overlapping rasters a point takes the first with data there (a void falls through to the next);
    a point on no raster, or on a void in every raster covering it, is named with its index."""
    a = np.full((10, 10), 100.0)  # lat 10..11, lon 10..11
    a[:3, :3] = -32768
    b = np.full((10, 20), 200.0)  # lat 10..11, lon 10..12
    b[:2, :2] = -32768
    b[7:, 13:16] = -32768
    dem = Dem(
        [
            read_raster("a.tif", geotiff(a, 10.0, 11.0, 0.1, "EPSG:4326", nodata=-32768)),
            read_raster("b.tif", geotiff(b, 10.0, 11.0, 0.1, "EPSG:4326", nodata=-32768)),
        ]
    )
    got = dem.elevations(np.array([10.5, 10.5, 10.75]), np.array([10.5, 11.5, 10.25]))
    assert got.tolist() == [100.0, 200.0, 200.0]
    with pytest.raises(DemError) as caught:
        dem.elevations(np.array([10.5, 10.5, 10.95, 10.15]), np.array([10.5, 12.5, 10.05, 11.45]))
    problems = dict(caught.value.problems)
    assert sorted(problems) == [1, 2, 3]
    assert "outside" in problems[1] and "a.tif" in problems[1] and "b.tif" in problems[1]
    assert problems[2] == "is on nodata (a void) in a.tif, b.tif"
    assert problems[3] == "is on nodata (a void) in b.tif"
    assert "(10.500000, 12.500000) is outside" in str(caught.value)


def test_profile_includes_both_ends_and_max_along_sees_the_ridge() -> None:
    """A profile across a projected raster's ridge starts and ends at the end points' elevations, has
    one sample per half cell (5 m on this 10 m raster; at most 30 m on any), and its maximum is the
    ridge crest, far above both ends."""
    land = Terrain()
    dem = Dem([read_raster("ridge.tif", land.raster())])
    (lat2, lon2), (lat3, lon3) = (-17.4 + 0.0027 * 2, -66.15), (-17.4 + 0.0027 * 3, -66.15)
    profile = dem.profile(lat2, lon2, lat3, lon3)
    ends = dem.elevations(np.array([lat2, lat3]), np.array([lon2, lon3]))
    assert profile[0] == pytest.approx(ends[0]) and profile[-1] == pytest.approx(ends[1])
    assert dem.spacing_m == pytest.approx(5.0)
    assert len(profile) == math.ceil(299.5 / 5) + 1
    assert len(dem.profile(lat2, lon2, lat3, lon3, spacing_m=30)) == math.ceil(299.5 / 30) + 1
    crest = land.z(land.tower[2][0], land.ridge_y)
    top = dem.max_along(lat2, lon2, lat3, lon3)
    assert crest - 10 < top < crest + 1
    assert top > max(ends) + 350


@BOTH
def test_srtm_import_sets_towers_and_hangars(api: Api) -> None:
    """POST /lines/{id}/terrain with the SRTM tile: 201, every tower and hangar of a line inside it takes
    the tile's elevation (rasterio's sample, at cell centres), marked "dem"; GET lists the stored tile."""
    points = [(36.60 + 0.01 * k, -118.30) for k in range(5)]
    line_id = _line_on_grid(api, "sierra", points)
    pad = {"name": "sierra H", "line_id": line_id, "lat": 36.60, "lon": -118.29}
    hangar = api.post("/hangars", "dispatcher", json=pad)
    assert hangar.status_code == 201, hangar.text
    done = _upload(api, line_id, (HGT.name, HGT.read_bytes()))
    assert done.status_code == 201, done.text
    summary = done.json()
    assert summary["towers_updated"] == 5 and summary["hangars_updated"] == 1
    assert summary["towers_kept"] == 0 and [r["name"] for r in summary["rasters"]] == [HGT.name]
    with rasterio.open(HGT) as ds:
        expected = [float(v[0]) for v in ds.sample([(lon, lat) for lat, lon in [*points, (36.60, -118.29)]])]
    towers, hangars = _towers(api, line_id), _hangars(api, line_id)
    got = [t["ground_elevation_m"] for t in towers] + [hangars[0]["elevation_m"]]
    assert np.abs(np.array(got) - expected).max() < 1.0
    assert all(140 <= z <= 4404 for z in got) and len(set(got)) > 1
    assert {t["ground_elevation_source"] for t in towers} == {"dem"} and hangars[0][
        "elevation_source"
    ] == "dem"
    assert summary["min_elevation_m"] == pytest.approx(min(got), abs=0.01)
    assert summary["max_elevation_m"] == pytest.approx(max(got), abs=0.01)
    listed = api.get(f"/lines/{line_id}/terrain").json()
    assert listed["count"] == 1
    stored = listed["data"][0]
    assert stored["name"] == HGT.name and stored["crs"] == "EPSG:4326" and "data" not in stored
    assert stored["size_bytes"] == HGT.stat().st_size
    assert stored["west"] == pytest.approx(-119.0004, abs=1e-3) and stored["north"] == pytest.approx(
        37.0004, abs=1e-3
    )


@BOTH
def test_projected_geotiff_gives_ridge_and_valley(api: Api, db_url: str) -> None:
    """A UTM GeoTIFF: the towers take the landscape's elevation at their reprojected positions (within
    1.5 m), a hangar in the valley its floor, and the stored DEM's `max_along` between towers 2 and 3
    finds the ridge between them."""
    land = Terrain()
    line = small_line(api)
    line_id = line["line_id"]
    lat_v, lon_v = land.valley_latlon
    pad = {"name": "valley", "line_id": line_id, "lat": lat_v, "lon": lon_v}
    valley = api.post("/hangars", "dispatcher", json=pad)
    assert valley.status_code == 201, valley.text
    done = _upload(api, line_id, ("ridge.tif", land.raster()))
    assert done.status_code == 201, done.text
    assert done.json()["hangars_updated"] == 3 and done.json()["rasters"][0]["crs"] == UTM_19S
    towers = _towers(api, line_id)
    expected = [land.z(x, y) for x, y in land.tower]
    assert [t["ground_elevation_m"] for t in towers] == pytest.approx(expected, abs=1.5)
    floor = next(h for h in _hangars(api, line_id) if h["name"] == "valley")["elevation_m"]
    assert floor == pytest.approx(land.z(*land.valley), abs=1.5)
    assert floor < towers[2]["ground_elevation_m"] - 250
    with db.session_factory(db.make_engine(db_url))() as session:
        dem = terrain.line_dem(session, line_id)
    assert dem is not None
    t2, t3 = towers[2], towers[3]
    top = dem.max_along(t2["lat"], t2["lon"], t3["lat"], t3["lon"], spacing_m=5)
    assert top > max(t2["ground_elevation_m"], t3["ground_elevation_m"]) + 350


@BOTH
def test_tower_outside_the_rasters_is_refused_and_nothing_written(api: Api) -> None:
    """A raster ending 100 m past tower 3: 422 naming towers 4 and 5 and the north hangar, and nothing
    changes: no raster stored, every elevation still 0 m with no source."""
    line_id = small_line(api)["line_id"]
    refused = _upload(api, line_id, ("short.tif", Terrain().raster(north_of_tower=3)))
    assert refused.status_code == 422, refused.text
    body = refused.json()
    assert "tower 4 (" in body["detail"] and "outside the rasters" in body["detail"]
    messages = [e["message"] for e in body["errors"]]
    assert any(m.startswith("tower 5 (") for m in messages)
    assert any(m.startswith("hangar 'test line H2' (") for m in messages)
    assert not any(m.startswith(("tower 3 (", "hangar 'test line H1'")) for m in messages)
    assert api.get(f"/lines/{line_id}/terrain").json()["count"] == 0
    towers, hangars = _towers(api, line_id), _hangars(api, line_id)
    assert {(t["ground_elevation_m"], t["ground_elevation_source"]) for t in towers} == {(0.0, None)}
    assert {(h["elevation_m"], h["elevation_source"]) for h in hangars} == {(0.0, None)}


@BOTH
def test_files_that_are_no_dem_are_refused_naming_them(api: Api) -> None:
    """Not a raster, a raster without CRS, a void-only raster, a badly named .hgt: 422 naming each file;
    with a good raster in the same request nothing is stored either."""
    line_id = small_line(api)["line_id"]
    land = Terrain()
    cases = {
        "notes.txt": (b"not a raster at all", "not a raster"),
        "plain.tif": (land.raster(crs=None), "no coordinate reference system"),
        "void.tif": (geotiff(np.full((4, 4), -32768.0), 0, 1, 0.1, "EPSG:4326", -32768), "no data"),
        "tile.hgt": (HGT.read_bytes(), "tile name"),
    }
    for name, (data, why) in cases.items():
        refused = _upload(api, line_id, (name, data))
        assert refused.status_code == 422, (name, refused.text)
        assert refused.json()["detail"].startswith(f"{name}: ") and why in refused.json()["detail"], name
    both = _upload(api, line_id, ("ridge.tif", land.raster()), ("notes.txt", b"x"))
    assert both.status_code == 422 and "notes.txt" in both.json()["detail"]
    assert "ridge.tif" not in both.json()["detail"]
    empty = api.post(f"/lines/{line_id}/terrain", "dispatcher", files=[])
    assert empty.status_code == 422
    assert api.get(f"/lines/{line_id}/terrain").json()["count"] == 0
    assert {t["ground_elevation_source"] for t in _towers(api, line_id)} == {None}


@BOTH
def test_given_elevations_are_kept_unless_overwrite(api: Api) -> None:
    """Elevations from the tower file ("import") and from a request ("manual") survive a DEM import, the
    rest become "dem"; the same file again replaces the stored raster; overwrite sets all from the DEM."""
    land = Terrain()
    csv_text = "seq,lat,lon,ground_elevation_m\n" + "".join(
        f"{k},{-17.4 + 0.0027 * k:.6f},-66.15,{'1234.5' if k in (1, 4) else ''}\n" for k in range(6)
    )
    line = api.post("/lines", "dispatcher", json={"name": "given"}).json()
    done = api.post(
        f"/lines/{line['id']}/towers/import", "dispatcher", files={"file": ("t.csv", csv_text, "text/csv")}
    )
    assert done.status_code == 201, done.text
    towers = _towers(api, line["id"])
    assert [t["ground_elevation_source"] for t in towers] == [None, "import", None, None, "import", None]
    patched = api.patch(f"/towers/{towers[2]['id']}", "dispatcher", json={"ground_elevation_m": 999})
    assert patched.json()["ground_elevation_source"] == "manual"
    pad = {"name": "given pad", "line_id": line["id"], "lat": -17.4, "lon": -66.149, "elevation_m": 2222}
    hangar = api.post("/hangars", "dispatcher", json=pad).json()
    assert hangar["elevation_source"] == "manual"

    first = _upload(api, line["id"], ("ridge.tif", land.raster()))
    assert first.status_code == 201, first.text
    assert (first.json()["towers_updated"], first.json()["towers_kept"]) == (3, 3)
    assert first.json()["hangars_kept"] == 1
    towers = _towers(api, line["id"])
    assert [t["ground_elevation_m"] for t in towers][1:3] == [1234.5, 999.0]
    assert towers[4]["ground_elevation_m"] == 1234.5 and towers[4]["ground_elevation_source"] == "import"
    assert towers[0]["ground_elevation_m"] == pytest.approx(land.z(*land.tower[0]), abs=1.5)
    assert _hangars(api, line["id"])[0]["elevation_m"] == 2222

    again = _upload(api, line["id"], ("ridge.tif", land.raster()), query="?overwrite=true")
    assert again.status_code == 201, again.text
    assert again.json()["towers_updated"] == 6 and again.json()["hangars_updated"] == 1
    assert api.get(f"/lines/{line['id']}/terrain").json()["count"] == 1
    towers = _towers(api, line["id"])
    assert {t["ground_elevation_source"] for t in towers} == {"dem"}
    expected = [land.z(x, y) for x, y in land.tower]
    assert [t["ground_elevation_m"] for t in towers] == pytest.approx(expected, abs=1.5)
    assert _hangars(api, line["id"])[0]["elevation_source"] == "dem"


@BOTH
def test_cli_terrain_import(api: Api, db_url: str, tmp_path: Path) -> None:
    """`towerpatrol terrain import --line NAME FILE`: sets the elevations (exit 0); a line unknown or a
    tower off the raster is an error naming it, exit 2, nothing written."""
    land = Terrain()
    line_id = small_line(api)["line_id"]
    good, short = tmp_path / "ridge.tif", tmp_path / "short.tif"
    good.write_bytes(land.raster())
    short.write_bytes(land.raster(north_of_tower=3))
    env = {"TOWERPATROL_DATABASE_URL": db_url}
    runner = CliRunner()
    off = runner.invoke(cli, ["terrain", "import", "--line", "test line", str(short)], env=env)
    assert off.exit_code == 2 and "tower 4 (" in off.stderr, off.output
    unknown = runner.invoke(cli, ["terrain", "import", "--line", "no such line", str(good)], env=env)
    assert unknown.exit_code == 2 and "no such line" in unknown.stderr
    assert {t["ground_elevation_source"] for t in _towers(api, line_id)} == {None}
    done = runner.invoke(cli, ["terrain", "import", "--line", str(line_id), str(good)], env=env)
    assert done.exit_code == 0, done.output
    assert "stored 1 raster(s) (ridge.tif)" in done.stdout and "towers: 6 set from the DEM" in done.stdout
    expected = [land.z(x, y) for x, y in land.tower]
    assert [t["ground_elevation_m"] for t in _towers(api, line_id)] == pytest.approx(expected, abs=1.5)


def test_demo_real_line_has_the_csv_elevations(tmp_path: Path) -> None:
    """`demo load`: the Santivañez–Palca towers carry the elevation file's values (source "import"), each
    sited hangar lies between the elevations of its three nearest towers (interpolated), and sim-1's
    mock is placed at its home hangar's elevation."""
    url = f"sqlite:///{tmp_path / 'demo.db'}"
    db.upgrade(url)
    engine = db.make_engine(url)
    load_demo(engine, SHARED)
    with ELEVATION_CSV.open(encoding="utf-8") as f:
        expected = {int(r["seq"]): float(r["ground_elevation_m"]) for r in csv.DictReader(f)}
    with db.session_factory(engine)() as s:
        line_id = s.scalars(select(Line.id).where(Line.name == REAL_LINE)).one()
        towers = s.scalars(select(Tower).where(Tower.line_id == line_id).order_by(Tower.number)).all()
        hangars = s.scalars(select(Hangar).where(Hangar.line_id == line_id)).all()
        home = point_vehicle(s, "udpout://127.0.0.1:14601").home
        pad = s.scalars(select(Hangar).where(Hangar.name == "I")).one()
    assert len(towers) == 499
    for seq in (0, 1, 92, 175, 250, 498):
        assert towers[seq].ground_elevation_m == expected[seq]
    assert {t.ground_elevation_source for t in towers} == {"import"}
    assert towers[0].ground_elevation_m == 3883.0
    lat = np.radians([t.lat for t in towers])
    lon = np.radians([t.lon for t in towers])
    ground = np.array([t.ground_elevation_m for t in towers])
    assert len(hangars) == 10
    for h in hangars:
        assert h.elevation_source == "interpolated"
        assert ground.min() <= h.elevation_m <= ground.max()
        hl, hn = math.radians(h.lat), math.radians(h.lon)
        d = np.arccos(np.clip(np.sin(lat) * np.sin(hl) + np.cos(lat) * np.cos(hl) * np.cos(lon - hn), -1, 1))
        near = ground[np.argsort(d)[:3]]
        assert near.min() - 0.01 <= h.elevation_m <= near.max() + 0.01
    assert len({h.elevation_m for h in hangars}) > 1
    assert home[2] == pad.elevation_m


def _mock_at(api: Api, hangar_id: int, line_id: int) -> Any:
    """A mock quadrotor (500x) standing on the pad of a hangar of the line."""
    from mission.mock.autopilot import MockAutopilot
    from mission.plan import UavProfile

    pad = next(h for h in _hangars(api, line_id) if h["id"] == hangar_id)
    home = (pad["lat"], pad["lon"], pad["elevation_m"])
    return MockAutopilot("udpin://127.0.0.1:0", home, UavProfile(15, 1800, 0.2), speedup=500, swap_s=30)


@BOTH
def test_a_ridge_raises_the_legs_over_it_and_the_plan_flies(api: Api) -> None:
    """The 400 m ridge between towers 2 and 3: the plan's survey gives every leg across it via points
    that climb over the crest with the 20 m terrain clearance, each over the DEM's ground by that (not
    the 120 m height limit's worth over the towers), and leaves the legs on the plain slope straight. The
    missions fly those via points: the crossing sorties clear the crest by 20 m, the mission check
    passes, and the plan flies to done on the mock."""
    from tests.app.test_plans import post_plan, wait_for

    land = Terrain()
    made = small_line(api)
    raster = land.raster()
    assert _upload(api, made["line_id"], ("ridge.tif", raster)).status_code == 201
    dem = Dem.from_bytes([("ridge.tif", raster)])
    t2, t3 = _towers(api, made["line_id"])[2:4]
    crest = dem.max_along(t2["lat"], t2["lon"], t3["lat"], t3["lon"])
    plan = wait_for(api, post_plan(api, made, start_hangar_id=made["hangar_ids"][0]).json()["id"], {"done"})
    legs = {(a, b): via for a, b, via in api.get(f"/plans/{plan['id']}/instance").json()["terrain"]["legs"]}
    span = legs[("2", "3")]
    # (the crest between the samples, 5 m apart on a ridge 40 m wide, is up to 2 m higher than they see)
    assert span and max(alt for _, _, alt in span) >= crest + 18
    for lat, lon, alt in (p for via in legs.values() for p in via or ()):
        over = alt - float(dem.elevations(np.array([lat]), np.array([lon]))[0])
        assert 20 <= over <= 22.5, (lat, lon, alt, over)
    assert all(legs[(a, b)] is None for a, b in (("0", "1"), ("1", "2"), ("3", "4"), ("4", "5")))
    crossing = 0
    for k, sortie in enumerate(plan["result"]["sorties"], 1):
        wpl = api.get(f"/plans/{plan['id']}/missions/{k}", params={"format": "wpl"}).text
        altitudes = [float(row.split("\t")[10]) for row in wpl.splitlines()[2:]]
        ends = (sortie["from"], sortie["to"])
        north = {int(t) >= 3 for t in sortie["towers"]} | {h.endswith("H2") for h in ends}
        if len(north) > 1:  # a stop on each side of the ridge
            crossing += 1
            assert max(altitudes) >= crest + 18, (k, sortie, altitudes)
    assert crossing >= 1
    mock = _mock_at(api, made["hangar_ids"][0], made["line_id"])
    mock.start()
    try:
        body = {"name": "v", "connection_url": f"udpout://127.0.0.1:{mock.address[1]}"}
        body |= {"uav_profile_id": made["uav_profile_id"], "home_hangar_id": made["hangar_ids"][0]}
        vehicle = api.post("/vehicles", "dispatcher", json=body)
        body = {"plan_id": plan["id"], "vehicle_id": vehicle.json()["id"]}
        dispatch = wait_dispatch(
            api, api.post("/dispatches", "dispatcher", json=body).json()["id"], {"done", "failed"}
        )
    finally:
        mock.stop()
    assert dispatch["status"] == "done", dispatch["error"]


@BOTH
def test_a_tower_too_short_for_the_terrain_clearance_makes_the_plan_infeasible(api: Api) -> None:
    """Tower 4 is 5 m tall: its inspection point (top + 10 m) is less than the 20 m terrain clearance
    over the ground, so the survey leaves every leg to it out, and the plan is infeasible naming those
    legs (instead of a mission the check would refuse); a dispatch of it is refused."""
    from tests.app.test_plans import post_plan, wait_for

    land = Terrain()
    made = small_line(api)
    assert _upload(api, made["line_id"], ("ridge.tif", land.raster())).status_code == 201
    short = _towers(api, made["line_id"])[4]
    assert api.patch(f"/towers/{short['id']}", "dispatcher", json={"height_m": 5.0}).status_code == 200
    plan = wait_for(api, post_plan(api, made, start_hangar_id=made["hangar_ids"][0]).json()["id"], {"done"})
    legs = api.get(f"/plans/{plan['id']}/instance").json()["terrain"]["legs"]
    assert not [leg for leg in legs if "4" in leg[:2]] and [leg for leg in legs if "5" in leg[:2]]
    assert plan["metrics"]["feasible"] is False
    blocked = [v for v in plan["result"]["violations"] if "not surveyed against the terrain" in v]
    assert blocked and all(" 4 " in v or "→ 4 " in v for v in blocked), blocked
    body = {"name": "v", "connection_url": "udpout://127.0.0.1:9", "uav_profile_id": made["uav_profile_id"]}
    body["home_hangar_id"] = made["hangar_ids"][0]
    vehicle_id = api.post("/vehicles", "dispatcher", json=body).json()["id"]
    dispatch = api.post("/dispatches", "dispatcher", json={"plan_id": plan["id"], "vehicle_id": vehicle_id})
    assert dispatch.status_code == 422 and "not feasible" in dispatch.text, dispatch.text
