"""The dashboard's own routes through the app: the page and its assets (all served here, none fetched from
elsewhere), who a key is, mission files of a done plan, and the stream of a dispatch."""

from __future__ import annotations

import json
import re

import pytest
from fastapi.testclient import TestClient
from pydantic import ValidationError
from sqlalchemy import update

from app import db
from app.api.dashboard import ASSETS, FILES
from app.main import create_app
from app.models import ROLES, Dispatch, Plan, Vehicle
from app.services.dispatch_store import DbDispatchStore
from mission.store import DispatchEvent, DispatchState, Status, Step
from tests.app.conftest import Api, service_settings, small_line
from tests.app.solvers import sortie_per_tower
from tests.app.test_plans import post_plan, wait_for

SVG_NS = "http://www.w3.org/2000/svg"


def done_plan(api: Api, towers: int = 3) -> dict[str, object]:
    made = small_line(api, towers=towers)
    plan_id = post_plan(api, made).json()["id"]
    return wait_for(api, plan_id, {"done", "failed"})


def test_the_page_and_every_asset_it_names_are_served_here(api: Api) -> None:
    """`/` is the page; each file it and the scripts name is served from /dashboard/, the vendored
    libraries too; no URL leaves the dashboard's own files (the vendored ones hold defaults the page never
    uses; the browser tests see that nothing is asked of another host)."""
    page = api.client.get("/")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    names = set(re.findall(r'"/dashboard/([\w./-]+)"', page.text))
    for path in ASSETS.iterdir():
        if path.is_dir():
            continue
        text = path.read_text(encoding="utf-8")
        names |= set(re.findall(r'"/dashboard/([\w./-]+)"', text))
        assert not [u for u in re.findall(r"https?://[^\s\"')]+", text) if u != SVG_NS], path.name
    assert {"app.js", "map.js", "style.css", "favicon.svg", "vendor/ol/ol.js", "vendor/ol/ol.css"} <= names
    assert "vendor/world-atlas/countries-50m.json" in names
    for name in names:
        assert api.client.get(f"/dashboard/{name}").status_code == 200, name
    assert api.client.get("/dashboard/app.js").headers["content-type"].startswith("text/javascript")
    assert api.client.get("/dashboard/app.js").headers["cache-control"] == "no-cache"
    ol = api.client.get("/dashboard/vendor/ol/ol.js")
    assert ol.headers["content-type"].startswith("text/javascript")
    assert "max-age" in ol.headers["cache-control"]
    atlas = api.client.get("/dashboard/vendor/world-atlas/countries-50m.json")
    assert atlas.headers["content-type"] == "application/json" and atlas.json()["type"] == "Topology"


def test_each_vendored_library_comes_with_its_licence() -> None:
    """Every vendor folder holds a licence file, and the vendor README names each folder."""
    vendor = ASSETS / "vendor"
    readme = (vendor / "README.md").read_text(encoding="utf-8")
    folders = [p for p in vendor.iterdir() if p.is_dir()]
    assert {p.name for p in folders} >= {"ol", "world-atlas"}
    for folder in folders:
        assert any(p.name.startswith("LICENSE") for p in folder.iterdir()), folder.name
        assert f"`{folder.name}/`" in readme, folder.name


def test_only_the_dashboard_files_can_be_named(api: Api) -> None:
    """Names outside the dashboard's files, traversal included, are 404 problems; licences and the
    README of the vendor folder are no assets either."""
    for name in (
        "nope.js",
        "..%2Fdashboard.py",
        "..%2F..%2Fsettings.py",
        "vendor/../../settings.py",
        "vendor/ol/../../../main.py",
        "vendor/ol/LICENSE.md",
        "vendor/README.md",
        "vendor/%2E%2E/%2E%2E/db.py",
        "/etc/passwd",
        "vendor",
    ):
        r = api.client.get(f"/dashboard/{name}")
        assert r.status_code == 404, name
    assert api.client.get("/dashboard/nope.js").json()["detail"] == "dashboard asset 'nope.js' does not exist"
    assert all(p.resolve().is_relative_to(ASSETS) for p in FILES.values())


def test_the_page_config_names_the_basemap_from_the_settings(api: Api, db_url: str) -> None:
    """/dashboard/config.json, asked without a key, has no basemap by default, and the configured XYZ
    template and its credit when set; a URL that is no tile template is refused when the settings load."""
    assert api.client.get("/dashboard/config.json").json() == {"basemap": None}
    template = "/tiles/{z}/{x}/{y}.png"
    settings = service_settings(db_url, basemap_url=template, basemap_attribution="© somebody")
    with TestClient(create_app(settings, solve=sortie_per_tower, warm_up=None)) as client:
        config = client.get("/dashboard/config.json")
    assert config.status_code == 200
    assert config.json() == {"basemap": {"url": template, "attribution": "© somebody"}}
    assert service_settings(db_url, basemap_url="").basemap_url is None
    for bad in ("/tiles/{z}/{x}.png", "ftp://tiles/{z}/{x}/{y}.png", "tiles/{z}/{x}/{y}"):
        with pytest.raises(ValidationError, match="TOWERPATROL_BASEMAP_URL"):
            service_settings(db_url, basemap_url=bad)


def test_me_names_the_key_and_its_role(api: Api) -> None:
    """GET /me answers each key's name and role, and 401 without a valid key."""
    for role in ROLES:
        me = api.get("/me", role).json()
        assert (me["name"], me["role"]) == (f"{role}-key", role)
    assert api.client.get("/me").status_code == 401
    assert api.client.get("/me", headers={"X-API-Key": "tp_wrong"}).status_code == 401


def test_mission_files_of_a_done_plan(api: Api, db_url: str) -> None:
    """Each sortie of a done plan downloads as a QGroundControl .plan and as WPL 110; a sortie it lacks
    is 404 and a plan not done is refused with the reason."""
    plan = done_plan(api, towers=3)
    sorties = len(plan["result"]["sorties"])
    for k in range(1, sorties + 1):
        qgc = api.get(f"/plans/{plan['id']}/missions/{k}")
        assert qgc.status_code == 200
        name = f"plan-{plan['id']}-sortie-{k}.plan"
        assert qgc.headers["content-disposition"] == f'attachment; filename="{name}"'
        items = qgc.json()["mission"]["items"]
        wpl = api.get(f"/plans/{plan['id']}/missions/{k}", params={"format": "wpl"})
        rows = wpl.text.splitlines()
        assert rows[0] == "QGC WPL 110" and len(rows) == len(items) + 1
    assert api.get(f"/plans/{plan['id']}/missions/{sorties + 1}").status_code == 404
    assert api.get(f"/plans/{plan['id']}/missions/1", params={"format": "kml"}).status_code == 422
    engine = db.make_engine(db_url)
    with engine.begin() as conn:
        conn.execute(update(Plan).where(Plan.id == plan["id"]).values(status="failed"))
    engine.dispose()
    refused = api.get(f"/plans/{plan['id']}/missions/1")
    assert refused.status_code == 422 and "only a done plan can be flown" in refused.json()["detail"]


def parse_sse(body: str) -> list[tuple[str, dict[str, object]]]:
    blocks = [b for b in body.split("\n\n") if b and not b.startswith(":")]
    out = []
    for block in blocks:
        fields = dict(line.split(": ", 1) for line in block.splitlines())
        out.append((fields["event"], json.loads(fields["data"])))
    return out


def test_the_stream_replays_a_finished_dispatch_and_ends(api: Api, db_url: str) -> None:
    """A finished dispatch's stream sends every stored event in order, then its final state, then ends."""
    plan = done_plan(api, towers=2)
    sessions = db.session_factory(db.make_engine(db_url))
    with sessions() as session:
        url = "udpout://127.0.0.1:9"
        vehicle = Vehicle(name="quad", connection_url=url, uav_profile_id=plan["uav_profile_id"])
        session.add(vehicle)
        session.flush()
        dispatch = Dispatch(plan_id=plan["id"], vehicle_id=vehicle.id, status="pending", replica="test")
        session.add(dispatch)
        session.commit()
        dispatch_id = dispatch.id
    store = DbDispatchStore(sessions, dispatch_id)
    kinds = ["dispatch started", "uploaded", "tower inspected", "landed", "dispatch done"]
    for k, kind in enumerate(kinds):
        store.append_event(DispatchEvent(kind, 1 if 0 < k < 4 else None, {"n": k}))
    store.save(DispatchState("p", "f", [Step.DONE], Status.DONE))

    r = api.get(f"/dispatches/{dispatch_id}/stream")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/event-stream")
    messages = parse_sse(r.text)
    assert [m["kind"] for e, m in messages if e == "event"] == kinds
    assert [m["detail"]["n"] for e, m in messages if e == "event"] == list(range(len(kinds)))
    last_kind, last = messages[-1]
    assert last_kind == "dispatch" and last["status"] == "done" and last["state"]["steps"] == ["done"]
    assert api.client.get(f"/dispatches/{dispatch_id}/stream").status_code == 401
    assert api.get("/dispatches/999/stream").status_code == 404
