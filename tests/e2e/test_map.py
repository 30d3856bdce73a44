"""The dashboard's map (OpenLayers, vendored) in headless Chromium with the network off, against the real
service: the real 499-tower Santivañez–Palca line drawn whole and fluid while panned and zoomed, labels
inside the map and clear of the vehicle markers, the scale bar and legend over no tower, a legend entry
for every symbol drawn, the basemap's credit, the hillshade of a line's terrain under the line; and a
dispatch's flown track and true position drawn from the telemetry rows the service stores (written here
as its runner would)."""

from __future__ import annotations

import csv
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import update

from app import db
from app.main import create_app
from app.models import Dispatch
from app.services.dispatch_store import DbDispatchStore
from mission.store import DispatchEvent, DispatchState, Status, Step
from tests.app.conftest import LINE_CSV, SHARED, Api, make_keys, service_settings, small_line
from tests.app.solvers import sortie_per_tower
from tests.app.test_plans import post_plan, wait_for
from tests.app.test_restart import Service
from tests.e2e.conftest import map_counts, outside_requests

pytestmark = pytest.mark.slow

OSM = "© OpenStreetMap contributors"
WAIT_MS = 30_000
RENDER_MEDIAN_MS = 50.0
"""The bound on the median time the map takes to draw one frame (OpenLayers' renderSync) while it is panned
and zoomed every frame. A display shows a frame every 16.7 ms; 50 ms (20 frames a second) still reads as
motion, and leaves room for a software canvas (no GPU) on a loaded two-core CI machine. The time between
frames is not bounded beyond MIN_FRAMES: on a loaded machine it is the scheduler's, not the map's."""
MIN_FRAMES = 20
"""The frames drawn at the least over the 5 s of panning and zooming: four a second, which only a map that
stalls the page misses."""


@dataclass
class Served:
    """The running service, its keys, the real line, and a small line with a done plan and a vehicle
    that nothing has yet said where it stands (no home hangar, no report)."""

    url: str
    db_url: str
    keys: dict[str, str]
    real_line_id: int
    towers: int
    small_line_id: int
    plan: dict[str, Any]
    vehicle_id: int


def import_real_line(api: Api) -> tuple[int, int]:
    """The whole Santivañez–Palca line with a hangar near each end; returns its id and tower count."""
    made = api.post("/lines", "dispatcher", json={"name": "Santivañez–Palca 230 kV", "attribution": OSM})
    assert made.status_code == 201, made.text
    line_id = made.json()["id"]
    with LINE_CSV.open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    body = "seq,lat,lon\n" + "".join(f"{r['seq']},{r['lat']},{r['lon']}\n" for r in rows)
    files = {"file": ("towers.csv", body, "text/csv")}
    assert api.post(f"/lines/{line_id}/towers/import", "dispatcher", files=files).status_code == 201
    for name, row in (("West", rows[0]), ("East", rows[-1])):
        h = {"name": name, "line_id": line_id, "lat": float(row["lat"]) + 0.003, "lon": float(row["lon"])}
        assert api.post("/hangars", "dispatcher", json=h | {"battery_sets": 6}).status_code == 201
    return line_id, len(rows)


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Served]:
    url = f"sqlite:///{tmp_path_factory.mktemp('map') / 'towerpatrol.db'}"
    db.upgrade(url)
    keys = make_keys(url)
    with TestClient(create_app(service_settings(url), solve=sortie_per_tower)) as client:
        api = Api(client, keys)
        real_line_id, towers = import_real_line(api)
        made = small_line(api, towers=4, name="short line")
        plan = wait_for(api, post_plan(api, made).json()["id"], {"done"})
        vehicle = {"name": "quad 7", "connection_url": "udpout://127.0.0.1:9"}
        made_vehicle = api.post(
            "/vehicles", "dispatcher", json=vehicle | {"uav_profile_id": made["uav_profile_id"]}
        )
        assert made_vehicle.status_code == 201, made_vehicle.text
    service = Service(url)
    service.start()
    try:
        yield Served(
            service.url, url, keys, real_line_id, towers, made["line_id"], plan, made_vehicle.json()["id"]
        )
    finally:
        service.stop()


def open_line(browser: Any, served: Served, line_id: int, towers: int) -> tuple[Any, list[str]]:
    """Sign in as a dispatcher and pick a line; returns the page and the URLs it asked of other hosts."""
    page = browser.new_page(viewport={"width": 1600, "height": 960})
    outside = outside_requests(page)
    page.goto(served.url + "/")
    page.fill("#key-input", served.keys["dispatcher"])
    page.click("#login-btn")
    page.wait_for_selector("#console", state="visible")
    page.click(f'.line-item[data-id="{line_id}"]')
    page.wait_for_function(f"window.tpMap.counts().towers === {towers}")
    page.wait_for_function("window.tpMap.olMap.getView().getAnimating() === false")
    return page, outside


# Each tower's dot on screen (CSS pixels from the map's top left) and the boxes of the controls over the
# map (the legend at its fullest, as the fit clears it).
SCREEN = """() => {
  const m = window.tpMap, map = m.olMap, box = m.container.getBoundingClientRect();
  const dots = m.towerFeatures.map((f) => map.getPixelFromCoordinate(f.getGeometry().getCoordinates()));
  m.legend.classList.add("full");
  const controls = {};
  for (const sel of [".legend", ".ol-scale-line", ".north", ".credits"]) {
    const r = m.container.querySelector(sel).getBoundingClientRect();
    controls[sel] = [r.left - box.left, r.top - box.top, r.right - box.left, r.bottom - box.top];
  }
  m.legend.classList.remove("full");
  return { dots, controls, size: map.getSize() };
}"""

# Pan in a loop and zoom in and out by 4x, one step each animation frame, rendered in that frame; then the
# same at 8 m a pixel around the line's middle tower, where tower labels are placed and decluttered.
# Returns every frame's length and the time each one took to render (ms).
FRAMES = """async (ms) => {
  const map = window.tpMap.olMap, view = map.getView();
  const home = view.getCenter(), r0 = view.getResolution();
  const frames = [], render = [];
  let c0 = home;
  const sweep = (res0, zoom) => new Promise((done) => {
    let start = null, last = null;
    const frame = (now) => {
      if (last !== null) frames.push(now - last);
      last = now;
      start ??= now;
      const k = (now - start) / ms;
      if (k >= 1) { done(); return; }
      const a = 2 * Math.PI * k;
      view.setResolution(res0 / (1 + (zoom - 1) * Math.sin(Math.PI * k)));
      view.setCenter([c0[0] + 300 * res0 * Math.sin(a), c0[1] + 150 * res0 * Math.cos(a)]);
      const t0 = performance.now();
      map.renderSync();
      render.push(performance.now() - t0);
      requestAnimationFrame(frame);
    };
    requestAnimationFrame(frame);
  });
  await sweep(r0, 4);
  const towers = window.tpMap.towerFeatures;
  view.setCenter(c0 = towers[towers.length >> 1].getGeometry().getCoordinates());
  await sweep(8, 2);
  view.setCenter(home);
  view.setResolution(r0);
  map.renderSync();
  return { frames, render };
}"""

# Centred on the line's middle tower at a resolution (map metres a pixel).
ZOOM_TO = """(res) => {
  const m = window.tpMap, view = m.olMap.getView();
  view.setCenter(m.towerFeatures[m.towerFeatures.length >> 1].getGeometry().getCoordinates());
  view.setResolution(res);
  m.olMap.renderSync();
}"""

# What OpenLayers placed in the frame drawn last, read from its declutter index: each box (CSS pixels
# from the map's top left) with its feature's kind and label, as a "mark" (a dot or square centred on its
# point, which labels keep clear of) or a "label" (offset from it), and the point on screen.
PLACED = """() => {
  const map = window.tpMap.olMap, frame = map.frameState_;
  return Object.values(frame.declutter || {}).flatMap((tree) => tree.all()).map((b) => {
    const box = [b.minX, b.minY, b.maxX, b.maxY].map((v) => v / frame.pixelRatio);
    const at = map.getPixelFromCoordinate(b.value.getGeometry().getCoordinates());
    const centred = Math.hypot((box[0] + box[2]) / 2 - at[0], (box[1] + box[3]) / 2 - at[1]) < 2;
    const role = centred ? "mark" : "label";
    return { kind: b.value.get("kind"), text: b.value.get("label"), role, box, at };
  });
}"""

LEGEND = """() => [...document.querySelectorAll('#legend [data-symbol]')]
  .filter((e) => !e.hidden).map((e) => e.dataset.symbol)"""


# A fleet vehicle 12 px from the map's left edge, half way down, drawn at once.
AT_LEFT_EDGE = """() => {
  const m = window.tpMap, map = m.olMap;
  const [lon, lat] = ol.proj.toLonLat(map.getCoordinateFromPixel([12, map.getSize()[1] / 2]));
  m.setFleet([{ id: 99, name: "quad far west", state: "docked", lat, lon, label: "quad far west" }]);
  map.renderSync();
}"""


def overlaps(a: list[float], b: list[float]) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def median(xs: list[float]) -> float:
    return sorted(xs)[len(xs) // 2]


def placed_labels(page: Any, dense: bool = False) -> list[dict[str, Any]]:
    """The labels OpenLayers drew in the last frame whose point is on the map; asserts that each one lies
    wholly inside the map and overlaps no other label and no tower dot or hangar square. Where the line is
    `dense` (a dot every few pixels), a hangar's label, which is always drawn, may lie over tower dots."""
    placed: list[dict[str, Any]] = page.evaluate(PLACED)
    width, height = page.evaluate("window.tpMap.olMap.getSize()")
    on_map = [x for x in placed if 0 <= x["at"][0] <= width and 0 <= x["at"][1] <= height]
    labels = [x for x in on_map if x["role"] == "label"]
    for label in labels:
        left, top, right, bottom = label["box"]
        assert left >= 0 and top >= 0 and right <= width and bottom <= height, label
        for other in placed:
            if other is label or (dense and label["kind"] == "hangar" and other["kind"] == "tower"):
                continue
            assert not overlaps(label["box"], other["box"]), (label, other)
    return labels


def tower_labels(page: Any) -> list[dict[str, Any]]:
    """The towers' labels the map asks OpenLayers to place at this view (LineMap.labels), before declutter."""
    return [x for x in page.evaluate("window.tpMap.labels()") if x["kind"] == "tower"]


def test_the_499_tower_line_is_drawn_whole_and_stays_fluid(browser: Any, served: Served) -> None:
    """All 499 towers and both hangars are drawn offline (nothing asked of another host), over the
    bundled countries with their credit; no tower lies under the scale bar, legend, north arrow or
    credits; the legend shows exactly the symbols drawn; panned and zoomed every frame, the map draws
    the median frame in under RENDER_MEDIAN_MS; zoomed in, OpenLayers places the towers' numbers inside
    the map, clear of each other and of every dot, dropping those that would collide."""
    page, outside = open_line(browser, served, served.real_line_id, served.towers)
    counts = map_counts(page)
    assert (counts["towers"], counts["hangars"]) == (served.towers, 2) == (499, 2)
    assert counts["hangarLabels"] == ["West · 6 sets", "East · 6 sets"]
    page.wait_for_function("window.tpMap.sources.world.getFeatures().length > 200")  # the countries
    assert page.inner_text("#basemap-attribution") == "Natural Earth"
    assert page.inner_text("#attribution") == OSM

    screen = page.evaluate(SCREEN)
    width, height = screen["size"]
    for x, y in screen["dots"]:
        assert 0 <= x <= width and 0 <= y <= height, (x, y)  # the whole line in view
        dot = [x - 6, y - 6, x + 6, y + 6]
        for name, box in screen["controls"].items():
            assert not overlaps(dot, box), (name, x, y)

    symbols = set(page.evaluate("window.tpMap.symbols()"))
    assert symbols == {"risk-none", "conductor", "hangar", "world"}  # nothing is scored on this line
    assert set(page.evaluate(LEGEND)) == symbols

    timed = page.evaluate(FRAMES, 2500)
    frames, render = timed["frames"], timed["render"]
    print(f"frames: {len(frames)}, median {median(frames):.1f} ms; render median {median(render):.1f} ms")
    assert len(frames) >= MIN_FRAMES, frames
    assert median(render) < RENDER_MEDIAN_MS, sorted(render)

    labels = placed_labels(page, dense=True)
    assert sorted(x["text"] for x in labels) == ["East · 6 sets", "West · 6 sets"]  # 499 numbers: a blur
    page.evaluate(ZOOM_TO, 8)  # towers some 40 px apart: each one's number has room
    towers = [x for x in placed_labels(page) if x["kind"] == "tower"]
    assert len(towers) == len(tower_labels(page)) > 10
    page.evaluate(ZOOM_TO, 25)  # some 13 px apart: declutter drops the numbers that would collide
    towers = [x for x in placed_labels(page) if x["kind"] == "tower"]
    assert 0 < len(towers) < len(tower_labels(page))
    declutter = (
        "window.tpMap.olMap.getLayers().getArray().filter((l) => l.getDeclutter()).map((l) => l.get('name'))"
    )
    assert set(page.evaluate(declutter)) == {"towers", "hangars", "vehicles", "hangarLabels"}  # one group
    assert outside == []


def telemetry_at(lat: float, lon: float, landed_state: str = "IN_AIR") -> dict[str, Any]:
    """One stored report, as the dispatch's runner writes it (app.jobs.dispatching.TelemetryRecorder)."""
    return {
        "sortie": 0,
        "time": datetime.now(UTC).isoformat(),
        "latitude_deg": lat,
        "longitude_deg": lon,
        "altitude_amsl_m": 2650.0,
        "battery_fraction": 0.8,
        "landed_state": landed_state,
        "armed": landed_state == "IN_AIR",
        "mission_current": 1,
        "mission_total": 6,
    }


FOLLOWED = "window.tpMap.drawn('vehicles').filter((v) => v.id === 'followed')"


def test_a_dispatch_is_drawn_where_its_telemetry_says_with_its_flown_track(
    browser: Any, served: Served
) -> None:
    """A dispatch (run by another replica) without a report has no marker, though its events name the
    start hangar; each stored report moves the followed marker there and lengthens the flown track drawn
    beside the planned route; after it fails 262 m from the hangar the marker stays at its last report;
    the legend lists every symbol drawn, and no vehicle marker covers a hangar's label."""
    plan = served.plan
    sessions = db.session_factory(db.make_engine(served.db_url))
    with sessions() as session:
        dispatch = Dispatch(
            plan_id=plan["id"], vehicle_id=served.vehicle_id, status="running", replica="elsewhere"
        )
        session.add(dispatch)
        session.commit()
        dispatch_id = dispatch.id
    store = DbDispatchStore(sessions, dispatch_id)
    sorties = plan["result"]["sorties"]
    state = DispatchState("short line", "f", [Step.PENDING] * len(sorties), Status.RUNNING)
    store.save(state)
    store.append_event(DispatchEvent("dispatch started", None, {}))
    store.append_event(DispatchEvent("pre-flight ok", 1, {"battery": 1.0, "needed": 0.4}))

    page, outside = open_line(browser, served, served.small_line_id, 4)
    page.wait_for_function(f"document.querySelector('#dispatch-id').textContent === '#{dispatch_id}'")
    page.wait_for_function("document.querySelectorAll('#events li').length === 2")
    page.wait_for_function(f"window.tpMap.drawn('tracks').some((t) => t.id === 'd{dispatch_id}')")
    assert map_counts(page)["vehicles"] == 0  # nothing says where it is: no marker, not at the start hangar
    assert page.inner_text("#dispatch-position") == "not reported"
    assert map_counts(page)["sorties"] == len(sorties)

    path = [(-17.4 + 0.0004 * k, -66.1495 + 0.0001 * k) for k in range(1, 6)]
    for lat, lon in path:
        with sessions() as session:
            session.execute(
                update(Dispatch).where(Dispatch.id == dispatch_id).values(telemetry=telemetry_at(lat, lon))
            )
            session.commit()
        page.wait_for_function(f"{FOLLOWED}.some((v) => v.lat === {lat} && v.lon === {lon})", timeout=WAIT_MS)
    page.wait_for_function(
        f"window.tpMap.drawn('tracks').some((t) => t.flown === {len(path)})", timeout=WAIT_MS
    )
    (track,) = page.evaluate("window.tpMap.drawn('tracks')")
    assert track == {"id": f"d{dispatch_id}", "planned": len(sorties), "flown": len(path)}
    counts = map_counts(page)
    assert (counts["vehicles"], counts["tracks"], counts["flown"]) == (1, 1, 1)
    symbols = set(page.evaluate("window.tpMap.symbols()"))
    assert {"sortie", "arrow", "planned", "flown", "followed", "hangar", "conductor"} <= symbols
    assert set(page.evaluate(LEGEND)) == symbols

    # it failed standing 262 m north of hangar H1, as its last report says
    lat, lon = -17.4 + 262 / 111_320, -66.149
    with sessions() as session:
        session.execute(
            update(Dispatch)
            .where(Dispatch.id == dispatch_id)
            .values(telemetry=telemetry_at(lat, lon, "ON_GROUND"))
        )
        session.commit()
    store.append_event(DispatchEvent("dispatch failed", 1, {}))
    store.save(
        DispatchState(
            "short line",
            "f",
            state.steps,
            Status.FAILED,
            "the vehicle stands 262 m from hangar 'short line H1'",
        )
    )
    page.wait_for_function(
        "document.querySelector('#dispatch-status').textContent === 'failed'", timeout=WAIT_MS
    )
    page.wait_for_function(f"{FOLLOWED}.some((v) => v.lat === {lat} && v.lon === {lon})", timeout=WAIT_MS)
    assert page.inner_text("#dispatch-position").startswith("last report ")
    (followed,) = page.evaluate(FOLLOWED)
    assert (followed["lat"], followed["lon"]) == (lat, lon)
    assert map_counts(page)["flown"] == 1  # the track it flew stays drawn

    # the followed marker over hangar H1 itself: its label stays clear of the marker
    page.evaluate("window.tpMap.setVehicle({ lat: -17.4, lon: -66.149, label: 'test' })")
    page.evaluate("window.tpMap.olMap.renderSync()")
    hangar_labels = [x["box"] for x in placed_labels(page) if x["kind"] == "hangar"]
    assert len(hangar_labels) == 2
    for mark in page.evaluate("window.tpMap.marks()"):
        assert not any(overlaps(mark["box"], box) for box in hangar_labels), mark

    # a fleet marker at the map's left edge: its name goes right of it, inside the map
    page.evaluate(AT_LEFT_EDGE)
    assert [x["kind"] for x in placed_labels(page)].count("vehicle") == 1
    assert outside == []


def test_a_configured_basemap_is_drawn_with_its_credit(browser: Any, tmp_path: Any) -> None:
    """With TOWERPATROL_BASEMAP_URL and _ATTRIBUTION set, the map asks the template for its tiles and shows
    the provider's credit beside Natural Earth's."""
    url = f"sqlite:///{tmp_path / 'towerpatrol.db'}"
    db.upgrade(url)
    keys = make_keys(url)
    service = Service(url)
    service.env["TOWERPATROL_BASEMAP_URL"] = "/tiles/{z}/{x}/{y}.png"
    service.env["TOWERPATROL_BASEMAP_ATTRIBUTION"] = "© test tiles"
    service.start()
    try:
        page = browser.new_page(viewport={"width": 1200, "height": 800})
        outside = outside_requests(page)
        with page.expect_request(lambda r: "/tiles/" in r.url) as tile:
            page.goto(service.url + "/")
            page.fill("#key-input", keys["viewer"])
            page.click("#login-btn")
            page.wait_for_selector("#console", state="visible")
        assert tile.value.url.startswith(service.url + "/tiles/")
        assert page.inner_text("#basemap-attribution") == "© test tiles · Natural Earth"
        assert outside == []
    finally:
        service.stop()


HILLSHADE = """() => {
  const m = window.tpMap;
  const [shown] = m.drawn("hillshade");
  return { shown,
    layers: Object.fromEntries(m.olMap.getLayers().getArray().map((l) => [l.get("name"), l.getZIndex()])),
    legend: !m.legend.querySelector('[data-symbol="hillshade"]').hidden };
}"""


def test_a_line_with_terrain_is_drawn_over_its_hillshade(browser: Any, tmp_path: Any) -> None:
    """A line in the SRTM tile N36W119 with the tile imported: the map draws its hillshade (loaded, placed by
    its extent over every tower) above the outlines and below the line, with a legend entry and the tile
    named in the credit, and drawn as fast as the map's bound asks while panned and zoomed; a line
    without terrain then shows none, and Natural Earth's credit alone."""
    url = f"sqlite:///{tmp_path / 'towerpatrol.db'}"
    db.upgrade(url)
    keys = make_keys(url)
    points = [(36.60 + 0.01 * k, -118.30 + 0.004 * k) for k in range(6)]
    with TestClient(create_app(service_settings(url))) as client:
        api = Api(client, keys)
        line_id = api.post("/lines", "dispatcher", json={"name": "Sierra"}).json()["id"]
        rows = "".join(f"{k},{lat},{lon}\n" for k, (lat, lon) in enumerate(points))
        files = {"file": ("t.csv", "seq,lat,lon\n" + rows, "text/csv")}
        assert api.post(f"/lines/{line_id}/towers/import", "dispatcher", files=files).status_code == 201
        hgt = SHARED / "data" / "dem" / "N36W119.hgt"
        tile = [("files", (hgt.name, hgt.read_bytes(), "application/octet-stream"))]
        assert api.post(f"/lines/{line_id}/terrain", "dispatcher", files=tile).status_code == 201
        flat = small_line(api, towers=3, name="no terrain")["line_id"]
    service = Service(url)
    service.start()
    try:
        page = browser.new_page(viewport={"width": 1200, "height": 800})
        outside = outside_requests(page)
        page.goto(service.url + "/")
        page.fill("#key-input", keys["viewer"])
        page.click("#login-btn")
        page.wait_for_selector("#console", state="visible")
        page.click(f'.line-item[data-id="{line_id}"]')
        page.wait_for_function("window.tpMap.counts().towers === 6 && window.tpMap.counts().hillshade === 1")
        got = page.evaluate(HILLSHADE)
        west, south, east, north = got["shown"]["extent"]
        assert all(west < lon < east and south < lat < north for lat, lon in points)
        assert got["shown"]["names"] == ["N36W119.hgt"] and got["legend"]
        layers = got["layers"]
        assert layers["world"] < layers["hillshade"] < layers["conductor"] < layers["towers"], layers
        assert page.inner_text("#basemap-attribution") == "terrain: N36W119.hgt · Natural Earth"
        render = page.evaluate(FRAMES, 2500)["render"]  # the image reprojected as it is panned and zoomed
        print(f"with the hillshade: render median {median(render):.1f} ms")
        assert median(render) < RENDER_MEDIAN_MS, sorted(render)

        page.click(f'.line-item[data-id="{flat}"]')
        page.wait_for_function("window.tpMap.counts().towers === 3")
        page.wait_for_timeout(500)  # time for a hillshade to come, were there one
        assert map_counts(page)["hillshade"] == 0 and page.evaluate(HILLSHADE)["shown"] is None
        assert page.inner_text("#basemap-attribution") == "Natural Earth"
        assert outside == []
    finally:
        service.stop()
