"""Ground elevations from a digital elevation model (DEM): the one adapter over rasterio (GDAL).

A `Dem` is one or more rasters (GeoTIFF, SRTM `.hgt`, anything GDAL reads) read whole into memory, so
that sampling is plain numpy, safe from any thread, and holds no file open. Positions come in as WGS84
degrees; a raster in another CRS (UTM, say) gets the points transformed into its CRS. Elevations are the
raster's values as they are, in its units: SRTM gives metres above the EGM96 geoid, which is what the
missions' AMSL altitudes mean. Where rasters overlap, a point takes the first raster that has data there.

Everything the planner and the mission builder need from terrain is here as plain arrays: elevations at
points (`elevations`), a sampled ground profile along a leg (`profile`) and its highest point
(`max_along`)."""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rasterio
from affine import Affine
from pyproj import Geod
from rasterio.crs import CRS
from rasterio.errors import NotGeoreferencedWarning, RasterioError
from rasterio.io import DatasetReader, MemoryFile
from rasterio.warp import transform, transform_bounds

WGS84 = CRS.from_epsg(4326)
# Rasters are held as float32 (4 bytes a cell): 60 million cells is 240 MB, about 50 SRTM 3" tiles.
MAX_CELLS = 60_000_000
MAX_PROFILE_POINTS = 1_000_000
_GEOD = Geod(ellps="WGS84")
M_PER_DEG = 111_320.0
"""A degree of latitude in metres (of longitude at the equator), for cells and slopes in degrees."""


class DemError(ValueError):
    """A raster that cannot serve as a DEM, or points it cannot give an elevation for; `problems` holds
    `(index of the point, why)` for each such point, the why worded to follow a name ("is outside …")."""

    def __init__(self, message: str, problems: Sequence[tuple[int, str]] = ()):
        super().__init__(message)
        self.problems = list(problems)


@dataclass(frozen=True, eq=False)
class Raster:
    """One band of elevations, NaN where the raster has no data, with its georeferencing: `transform`
    maps (column, row) of a cell's corner to x, y in `crs`."""

    name: str
    crs: CRS
    transform: Affine
    values: np.ndarray
    bounds: tuple[float, float, float, float]
    """west, south, east, north in WGS84 degrees (of the raster's footprint; a projected raster's
    footprint is not a lat/lon rectangle, so this box is a little larger)."""

    @property
    def crs_string(self) -> str:
        """`EPSG:32611` where the CRS has an EPSG code, its WKT otherwise."""
        return str(self.crs.to_string())

    def describe(self) -> str:
        west, south, east, north = self.bounds
        return f"{self.name}: lat {south:.4f} to {north:.4f}, lon {west:.4f} to {east:.4f}"


def _from_dataset(name: str, ds: DatasetReader) -> Raster:
    if ds.count < 1:
        raise DemError(f"{name}: the raster has no band")
    if ds.crs is None:
        raise DemError(
            f"{name}: the raster has no coordinate reference system (CRS); add one, e.g. "
            "`gdal_edit.py -a_srs EPSG:4326 FILE`"
        )
    if ds.transform.is_identity:
        raise DemError(f"{name}: the raster is not georeferenced (no geotransform)")
    if ds.width * ds.height > MAX_CELLS:
        raise DemError(
            f"{name}: {ds.width} × {ds.height} cells, at most {MAX_CELLS:,} in one raster: "
            "crop it to the line"
        )
    band = ds.read(1, masked=True)
    values = np.ma.filled(band.astype(np.float32), np.nan)
    if not np.isfinite(values).any():
        raise DemError(f"{name}: the raster has no data (every cell is nodata)")
    try:
        west, south, east, north = transform_bounds(ds.crs, WGS84, *ds.bounds, densify_pts=21)
    except RasterioError as exc:
        raise DemError(f"{name}: its CRS cannot be transformed to WGS84 ({exc})") from None
    return Raster(name, ds.crs, ds.transform, values, (west, south, east, north))


def _unreadable(name: str) -> DemError:
    hint = ""
    if name.lower().endswith(".hgt"):
        hint = " (an SRTM .hgt file must keep its tile name, such as N36W119.hgt)"
    return DemError(f"{name}: not a raster GDAL can read (GeoTIFF, SRTM .hgt, …){hint}")


def read_raster(name: str, data: bytes) -> Raster:
    """A raster from the bytes of a file named `name` (the name tells GDAL the format of an SRTM tile)."""
    try:
        with MemoryFile(data, filename=name) as mem, mem.open() as ds:
            return _from_dataset(name, ds)
    except RasterioError:
        raise _unreadable(name) from None


def open_raster(path: str | Path) -> Raster:
    """A raster from a file."""
    path = Path(path)
    try:
        with rasterio.open(path) as ds:
            return _from_dataset(path.name, ds)
    except RasterioError:
        raise _unreadable(path.name) from None


def _bilinear(raster: Raster, lat: np.ndarray, lon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Elevations at the points (NaN on nodata) and whether each point lies on the raster at all.

    Cell values stand at cell centres; between the outermost centres and the raster's edge the nearest
    centre's row or column is used. A neighbour without data that carries weight makes the point NaN."""
    if raster.crs == WGS84:
        x, y = lon, lat
    else:
        xs, ys = transform(WGS84, raster.crs, lon.tolist(), lat.tolist())
        x, y = np.asarray(xs, float), np.asarray(ys, float)
    inv = ~raster.transform
    col = inv.a * x + inv.b * y + inv.c
    row = inv.d * x + inv.e * y + inv.f
    height, width = raster.values.shape
    with np.errstate(invalid="ignore"):
        inside = np.isfinite(col) & np.isfinite(row) & (col >= 0) & (col <= width) & (row >= 0)
        inside &= row <= height
    out = np.full(lat.shape, np.nan)
    if not inside.any():
        return out, inside
    fc = np.clip(col[inside] - 0.5, 0, width - 1)
    fr = np.clip(row[inside] - 0.5, 0, height - 1)
    c0 = np.clip(np.floor(fc).astype(np.intp), 0, max(width - 2, 0))
    r0 = np.clip(np.floor(fr).astype(np.intp), 0, max(height - 2, 0))
    c1, r1 = np.minimum(c0 + 1, width - 1), np.minimum(r0 + 1, height - 1)
    tc, tr = np.clip(fc - c0, 0, 1), np.clip(fr - r0, 0, 1)
    v = raster.values
    total = np.zeros(fc.shape)
    for rows, cols, weight in (
        (r0, c0, (1 - tr) * (1 - tc)),
        (r0, c1, (1 - tr) * tc),
        (r1, c0, tr * (1 - tc)),
        (r1, c1, tr * tc),
    ):
        cell = v[rows, cols].astype(float)
        total += np.where(weight > 0, weight * cell, 0.0)
    out[inside] = total
    return out, inside


class Dem:
    """Ground elevations from one or more rasters; a point takes the first raster with data there."""

    def __init__(self, rasters: Sequence[Raster]):
        if not rasters:
            raise ValueError("a DEM needs at least one raster")
        self.rasters = list(rasters)

    @classmethod
    def from_files(cls, paths: Iterable[str | Path]) -> Dem:
        return cls([open_raster(p) for p in paths])

    @classmethod
    def from_bytes(cls, files: Iterable[tuple[str, bytes]]) -> Dem:
        """From `(file name, contents)` pairs, such as uploads or rasters stored in the database."""
        return cls([read_raster(name, data) for name, data in files])

    def coverage(self, most: int = 5) -> str:
        """What the rasters cover, in words (for messages)."""
        shown = "; ".join(r.describe() for r in self.rasters[:most])
        more = len(self.rasters) - most
        return shown + (f"; and {more} more" if more > 0 else "")

    def elevations(self, lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
        """Bilinear ground elevations at WGS84 points (degrees), in the shape of `lat`; `DemError` names
        every point outside all rasters or on nodata (an SRTM void) in all that cover it."""
        lat_a, lon_a = np.broadcast_arrays(np.asarray(lat, float), np.asarray(lon, float))
        shape = lat_a.shape
        lat_f, lon_f = lat_a.ravel(), lon_a.ravel()
        out = np.full(lat_f.shape, np.nan)
        void: list[list[str]] = [[] for _ in range(lat_f.size)]
        valid = np.isfinite(lat_f) & np.isfinite(lon_f) & (np.abs(lat_f) <= 90) & (np.abs(lon_f) <= 180)
        todo = np.flatnonzero(valid)
        for raster in self.rasters:
            if not todo.size:
                break
            values, inside = _bilinear(raster, lat_f[todo], lon_f[todo])
            found = np.isfinite(values)
            out[todo[found]] = values[found]
            for k in todo[inside & ~found]:
                void[k].append(raster.name)
            todo = todo[~found]
        if np.isnan(out).any():
            problems: list[tuple[int, str]] = []
            for k in np.flatnonzero(np.isnan(out)).tolist():
                if not valid[k]:
                    why = "is not a position (latitude -90..90, longitude -180..180)"
                elif void[k]:
                    why = f"is on nodata (a void) in {', '.join(void[k])}"
                else:
                    why = f"is outside the rasters (covering {self.coverage()})"
                problems.append((k, why))
            shown = "; ".join(f"({lat_f[k]:.6f}, {lon_f[k]:.6f}) {why}" for k, why in problems[:5])
            more = f"; and {len(problems) - 5} more" if len(problems) > 5 else ""
            raise DemError(f"no elevation for {len(problems)} point(s): {shown}{more}", problems)
        return out.reshape(shape)

    @property
    def spacing_m(self) -> float:
        """The profiles' default step: half the finest raster's cell (so the samples see every crest it
        has), between 1 and 30 m."""
        cells = []
        for r in self.rasters:
            size = min(abs(r.transform.a), abs(r.transform.e))
            if r.crs.is_geographic:
                lat = math.radians((r.bounds[1] + r.bounds[3]) / 2)
                size *= M_PER_DEG * max(math.cos(lat), 0.01)
            cells.append(size)
        return min(max(min(cells) / 2, 1.0), 30.0)

    def profile(
        self, lat1: float, lon1: float, lat2: float, lon2: float, spacing_m: float | None = None
    ) -> np.ndarray:
        """Ground elevations along the geodesic from point 1 to point 2, both ends included, at equal steps
        of at most `spacing_m` (default `self.spacing_m`): sample i of n + 1 lies i / n of the way."""
        if spacing_m is None:
            spacing_m = self.spacing_m
        if not (math.isfinite(spacing_m) and spacing_m > 0):
            raise ValueError(f"spacing_m must be positive, got {spacing_m}")
        distance = _GEOD.inv(lon1, lat1, lon2, lat2)[2]
        steps = max(1, math.ceil(distance / spacing_m))
        if steps + 1 > MAX_PROFILE_POINTS:
            raise ValueError(f"{steps + 1} profile points over {distance:.0f} m: use a larger spacing_m")
        line = _GEOD.inv_intermediate(
            lon1, lat1, lon2, lat2, npts=steps + 1, initial_idx=0, terminus_idx=0, return_back_azimuth=True
        )
        return self.elevations(np.asarray(line.lats, float), np.asarray(line.lons, float))

    def max_along(
        self, lat1: float, lon1: float, lat2: float, lon2: float, spacing_m: float | None = None
    ) -> float:
        """The highest ground of `profile` (for terrain clearance on a leg)."""
        return float(np.max(self.profile(lat1, lon1, lat2, lon2, spacing_m)))


# A hillshade image's longest side (pixels) and the light it is lit by (the usual: from the north-west,
# 45° up).
HILLSHADE_MAX_PX = 1024
LIGHT_AZIMUTH_DEG, LIGHT_ALTITUDE_DEG = 315.0, 45.0


def _cell_deg(raster: Raster) -> float:
    """The raster's finer cell side in degrees (a projected raster's metres taken at the equator's rate)."""
    size = min(abs(raster.transform.a), abs(raster.transform.e))
    return size if raster.crs.is_geographic else size / M_PER_DEG


def hillshade_grid(
    rasters: Sequence[Raster], bbox: tuple[float, float, float, float], max_px: int = HILLSHADE_MAX_PX
) -> tuple[Affine, int, int, tuple[float, float, float, float]]:
    """A WGS84 grid of square cells over `bbox` (west, south, east, north), no finer than the rasters'
    finest cell and at most `max_px` cells on its long side: its transform, width, height and extent
    (`bbox` grown east and south to whole cells)."""
    west, south, east, north = bbox
    span = max(east - west, north - south)
    cell = max(min(_cell_deg(r) for r in rasters), span / max_px)
    width = min(max(1, math.ceil((east - west) / cell - 1e-9)), max_px)
    height = min(max(1, math.ceil((north - south) / cell - 1e-9)), max_px)
    extent = (west, north - height * cell, west + width * cell, north)
    return Affine(cell, 0.0, west, 0.0, -cell, north), width, height, extent


def warped(rasters: Sequence[Raster], transform_: Affine, width: int, height: int) -> np.ndarray:
    """The rasters' elevations on a WGS84 grid (bilinear), NaN where none has data; where they overlap,
    a cell takes the first raster with data there, as points do."""
    from rasterio.warp import Resampling, reproject

    out = np.full((height, width), np.nan, np.float32)
    for raster in rasters:
        part = np.full((height, width), np.nan, np.float32)
        reproject(
            raster.values,
            part,
            src_transform=raster.transform,
            src_crs=raster.crs,
            src_nodata=np.nan,
            dst_transform=transform_,
            dst_crs=WGS84,
            dst_nodata=np.nan,
            resampling=Resampling.bilinear,
        )
        todo = np.isnan(out)
        out[todo] = part[todo]
        if not np.isnan(out).any():
            break
    return out


def shade(z: np.ndarray, transform_: Affine) -> np.ndarray:
    """Hillshade (0 dark .. 1 lit, NaN where `z` or a neighbour is NaN) of elevations in metres on a
    north-up WGS84 grid: the cosine between each cell's surface normal and the light from
    LIGHT_AZIMUTH_DEG (clockwise from north) at LIGHT_ALTITUDE_DEG, its degrees taken as metres (a
    degree of longitude shrinking with the cosine of the latitude)."""
    height = z.shape[0]
    lat = transform_.f + transform_.e * (np.arange(height) + 0.5)
    dy_m = abs(transform_.e) * M_PER_DEG
    dx_m = transform_.a * M_PER_DEG * np.maximum(np.cos(np.radians(lat)), 0.01)[:, None]
    z = z.astype(float)
    if min(z.shape) < 2:
        return np.where(np.isnan(z), np.nan, math.sin(math.radians(LIGHT_ALTITUDE_DEG)))
    dz_drow, dz_dcol = np.gradient(z)
    east, north = dz_dcol / dx_m, -dz_drow / dy_m  # rows run south
    az, alt = math.radians(LIGHT_AZIMUTH_DEG), math.radians(LIGHT_ALTITUDE_DEG)
    light = (math.sin(az) * math.cos(alt), math.cos(az) * math.cos(alt), math.sin(alt))
    lit = (-east * light[0] - north * light[1] + light[2]) / np.sqrt(east**2 + north**2 + 1.0)
    return np.clip(lit, 0.0, 1.0)


def png(grey: np.ndarray) -> bytes:
    """A grey-and-alpha PNG of values 0..1 (NaN transparent), encoded by GDAL's PNG driver."""
    height, width = grey.shape
    valid = np.isfinite(grey)
    bands = np.stack(
        [np.where(valid, np.round(np.nan_to_num(grey) * 255), 0), np.where(valid, 255, 0)]
    ).astype(np.uint8)
    with warnings.catch_warnings(), MemoryFile() as mem:
        warnings.simplefilter("ignore", NotGeoreferencedWarning)  # an image: placed by its extent
        with mem.open(driver="PNG", width=width, height=height, count=2, dtype="uint8") as ds:
            ds.write(bands)
        return bytes(mem.read())
