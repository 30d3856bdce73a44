"""GET /plans/{id}/missions.zip: every sortie's mission file of a done plan in one zip, each as the
per-sortie route gives it; 404 for an unknown plan, 409 for a plan not done."""

from __future__ import annotations

import io
import zipfile

from sqlalchemy import update

from app import db
from app.models import Plan
from tests.app.conftest import Api, small_line
from tests.app.test_plans import post_plan, wait_for


def test_every_sortie_in_one_zip_as_the_sortie_route_gives_it(api: Api) -> None:
    """A plan of 12 sorties zips 12 files per format, named and worded as /missions/{k} serves them."""
    made = small_line(api, towers=12)
    plan = wait_for(api, post_plan(api, made).json()["id"], {"done", "failed"})
    assert plan["status"] == "done", plan["status_reason"]
    sorties = len(plan["result"]["sorties"])
    assert sorties == 12  # the test solver flies one tower a sortie
    for fmt, suffix in (("plan", "plan"), ("wpl", "waypoints")):
        r = api.get(f"/plans/{plan['id']}/missions.zip", params={"format": fmt})
        assert r.status_code == 200, r.text
        assert r.headers["content-type"] == "application/zip"
        assert (
            r.headers["content-disposition"] == f'attachment; filename="plan-{plan["id"]}-missions-{fmt}.zip"'
        )
        with zipfile.ZipFile(io.BytesIO(r.content)) as archive:
            assert archive.testzip() is None
            names = archive.namelist()
            assert names == [f"plan-{plan['id']}-sortie-{k}.{suffix}" for k in range(1, sorties + 1)]
            for k in (1, sorties):
                one = api.get(f"/plans/{plan['id']}/missions/{k}", params={"format": fmt})
                assert archive.read(names[k - 1]).decode() == one.text
    assert api.get(f"/plans/{plan['id']}/missions.zip").headers["content-disposition"].endswith('-plan.zip"')


def test_an_unknown_plan_is_404_a_plan_not_done_409_a_bad_format_422(api: Api, db_url: str) -> None:
    """No plan: 404 naming it; a plan not done: 409 saying its status; format kml: 422."""
    missing = api.get("/plans/999/missions.zip")
    assert missing.status_code == 404 and "999" in missing.json()["detail"]
    made = small_line(api, towers=2)
    plan = wait_for(api, post_plan(api, made).json()["id"], {"done", "failed"})
    assert api.get(f"/plans/{plan['id']}/missions.zip", params={"format": "kml"}).status_code == 422
    engine = db.make_engine(db_url)
    with engine.begin() as conn:
        conn.execute(update(Plan).where(Plan.id == plan["id"]).values(status="running"))
    engine.dispose()
    refused = api.get(f"/plans/{plan['id']}/missions.zip")
    assert refused.status_code == 409, refused.text
    assert refused.json()["detail"] == f"plan {plan['id']} is running: only a done plan has mission files"
    assert api.client.get(f"/plans/{plan['id']}/missions.zip").status_code == 401
