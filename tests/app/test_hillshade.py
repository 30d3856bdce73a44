"""GET /lines/{id}/terrain/hillshade: the line's terrain as a grey PNG lit from the north-west, placed by
its WGS84 extent, bounded in size, and a 404 naming the line when it has none."""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np
from rasterio.errors import NotGeoreferencedWarning
from rasterio.io import MemoryFile

from tests.app.conftest import BOTH, Api
from tests.app.test_terrain import HGT, _line_on_grid, _upload, geotiff

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
# A cone 1000 m high and 0.015° in radius on flat ground 200 m up, at the middle of a line of towers.
CONE_LAT, CONE_LON, CONE_R, CONE_H = 10.0, 20.02, 0.015, 1000.0
RES = 0.0005
WEST, NORTH = 19.9, 10.1


def cone(height_m: float = CONE_H) -> bytes:
    rows, cols = np.mgrid[0:400, 0:480]
    lat, lon = NORTH - (rows + 0.5) * RES, WEST + (cols + 0.5) * RES
    r = np.hypot(lat - CONE_LAT, (lon - CONE_LON) * np.cos(np.radians(CONE_LAT)))
    return geotiff(200.0 + height_m * np.clip(1 - r / CONE_R, 0, None), WEST, NORTH, RES, "EPSG:4326")


def image(response: Any) -> tuple[np.ndarray, tuple[float, ...]]:
    """The PNG's bands (grey, alpha) and the extent its header gives."""
    content: bytes = response.content
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotGeoreferencedWarning)  # an image, placed by its extent
        with MemoryFile(content) as mem, mem.open() as ds:
            bands = ds.read()
    extent = tuple(float(v) for v in response.headers["X-Extent"].split(","))
    return bands, extent


def pixel(bands: np.ndarray, extent: tuple[float, ...], lat: float, lon: float) -> tuple[int, int]:
    """The grey and alpha of the pixel at a position."""
    west, south, east, north = extent
    _, height, width = bands.shape
    col = int((lon - west) / (east - west) * width)
    row = int((north - lat) / (north - south) * height)
    return int(bands[0, row, col]), int(bands[1, row, col])


def cone_line(api: Api) -> int:
    points = [(CONE_LAT, 20.0 + 0.01 * k) for k in range(5)]
    line_id = _line_on_grid(api, "cone", points)
    done = _upload(api, line_id, ("cone.tif", cone()))
    assert done.status_code == 201, done.text
    return line_id


@BOTH
def test_the_hillshade_lights_north_west_slopes_and_covers_the_towers(api: Api) -> None:
    """A viewer gets a grey PNG whose extent holds every tower with a margin; the cone's north-western
    flank is brighter than its south-eastern one, flat ground in between; a raster of the same name
    imported again gives a new image (flat ground: no flank brighter)."""
    line_id = cone_line(api)
    got = api.get(f"/lines/{line_id}/terrain/hillshade")
    assert got.status_code == 200, got.text
    assert got.headers["content-type"] == "image/png" and got.content[:8] == PNG_SIGNATURE
    bands, extent = image(got)
    west, south, east, north = extent
    assert bands.shape[0] == 2 and max(bands.shape[1:]) <= 1024
    assert (
        west < 20.0 - 0.005 and east > 20.04 + 0.005 and south < CONE_LAT - 0.005 < CONE_LAT + 0.005 < north
    )
    north_west = pixel(bands, extent, CONE_LAT + 0.005, CONE_LON - 0.005)
    south_east = pixel(bands, extent, CONE_LAT - 0.005, CONE_LON + 0.005)
    flat = pixel(bands, extent, CONE_LAT, 19.995)
    assert north_west[1] == south_east[1] == flat[1] == 255
    assert north_west[0] > flat[0] + 20 > south_east[0] + 40, (north_west, flat, south_east)
    assert abs(flat[0] - 255 * np.sin(np.radians(45))) <= 2

    assert _upload(api, line_id, ("cone.tif", cone(0.0))).status_code == 201
    bands, extent = image(api.get(f"/lines/{line_id}/terrain/hillshade"))
    greys = [
        pixel(bands, extent, lat, lon)[0] for lat, lon in ((10.005, 20.015), (9.995, 20.025), (10.0, 19.995))
    ]
    assert max(greys) - min(greys) <= 1


def test_the_srtm_tile_is_capped_in_size_and_transparent_off_it(api: Api) -> None:
    """Towers across the SRTM tile: the image is 1024 px on its long side (the tile's cells would give
    more), covers every tower, and is transparent past the tile's edge (the margin), opaque on it."""
    points = [(36.05, -118.95), (36.5, -118.5), (36.95, -118.05)]
    line_id = _line_on_grid(api, "across the tile", points)
    assert _upload(api, line_id, (HGT.name, HGT.read_bytes())).status_code == 201
    start = time.perf_counter()
    got = api.get(f"/lines/{line_id}/terrain/hillshade")
    made_s = time.perf_counter() - start
    assert got.status_code == 200, got.text
    bands, extent = image(got)
    assert max(bands.shape[1:]) == 1024
    west, south, east, north = extent
    assert all(west < lon < east and south < lat < north for lat, lon in points)
    assert pixel(bands, extent, 35.98, -118.5)[1] == 0 and pixel(bands, extent, 36.5, -118.5)[1] == 255
    start = time.perf_counter()
    again = api.get(f"/lines/{line_id}/terrain/hillshade")
    assert again.content == got.content and time.perf_counter() - start < made_s / 2  # kept in memory


def test_no_terrain_is_a_404_naming_the_line(api: Api) -> None:
    line_id = _line_on_grid(api, "flatland", [(10.0, 20.0), (10.01, 20.0)])
    got = api.get(f"/lines/{line_id}/terrain/hillshade")
    assert got.status_code == 404 and got.headers["content-type"] == "application/problem+json"
    assert f"line {line_id} ('flatland') has no terrain" in got.json()["detail"]
    missing = api.get("/lines/9999/terrain/hillshade")
    assert missing.status_code == 404 and "line 9999 does not exist" in missing.json()["detail"]
    assert api.get(f"/lines/{line_id}/terrain/hillshade", headers={"X-API-Key": "nope"}).status_code == 401
