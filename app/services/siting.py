"""Hangar siting for a line (`planner.siting`): k-means layouts and the fewest hangars that serve every
tower, each planned with the planner, and optionally the chosen layout stored as the line's hangars. A
request is checked and stored as a siting run (`create_siting`); its job (`app.jobs.siting`) plans.

planner.siting pulls in scikit-learn and HiGHS, so it is imported when siting runs."""

from __future__ import annotations

from typing import Any

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.db import after_commit
from app.errors import Conflict, InvalidInput
from app.jobs.queue import JobQueue
from app.models import Hangar, Line, SitingRun, UavProfile
from app.models.status import RunStatus
from app.schemas.siting import SitingRequest
from app.services import crud
from app.services.plans import tower_nodes, uav_of
from planner import InstanceError, Weights
from planner.geo import to_wgs84


def siting_spec(session: Session, line_id: int, data: SitingRequest) -> dict[str, Any]:
    """The planner input of a siting request (the line's towers and the UAV), checked as far as that
    takes no planning: the profile, what to compare, and every k against the line's tower groups."""
    from planner.siting import SitingError
    from planner.siting.compare import kmeans_layouts
    from planner.siting.io import parse_siting

    line = crud.get_or_404(session, Line, line_id, "line")
    profile = session.get(UavProfile, data.uav_profile_id)
    if profile is None:
        raise InvalidInput(
            f"uav_profile_id: UAV profile {data.uav_profile_id} does not exist", "uav_profile_id"
        )
    if not data.k and not data.fewest:
        raise InvalidInput("k: give hangar counts to compare, or set fewest", "k")
    if data.choose_k is not None and data.choose_k not in data.k and not data.fewest:
        raise InvalidInput(f"choose_k: no layout with k = {data.choose_k} is compared", "choose_k")
    towers, _ = tower_nodes(session, line, profile)
    hangars = [{"id": "seed", "lat": towers[0]["lat"], "lon": towers[0]["lon"]}]
    if data.max_departures is not None:
        hangars[0]["max_departures"] = data.max_departures
    spec = {"name": line.name, "crs": "wgs84", "towers": towers, "hangars": hangars, "uav": uav_of(profile)}
    try:
        if data.k:
            kmeans_layouts(parse_siting(spec), sorted(set(data.k)), data.seed)
    except (SitingError, InstanceError, ValueError) as exc:
        raise InvalidInput(f"siting: {exc}", "body") from None
    return spec


def layouts_of(spec: dict[str, Any], data: SitingRequest) -> tuple[list[dict[str, Any]], int | None]:
    """Plan each layout the request compares (the CPU-bound part: seconds a layout); the layouts, their
    hangars also in WGS84, and the index of the chosen one (None: none serves every tower)."""
    from planner.siting import SitingError, choose, compare, plan_layout, sites_needed
    from planner.siting.compare import solver_planner
    from planner.siting.io import parse_siting

    try:
        problem = parse_siting(spec)
        planner = solver_planner(Weights(), time_limit_s=data.time_limit_s, seed=data.seed)
        results = compare(problem, sorted(set(data.k)), planner, seed=data.seed) if data.k else []
        if data.fewest:
            results.append(plan_layout(problem, sites_needed(problem), planner))
    except (SitingError, InstanceError, ValueError) as exc:
        raise InvalidInput(f"siting: {exc}", "body") from None
    assert problem.origin_lat_lon is not None
    layouts = []
    for r in results:
        d = r.to_dict()
        if len(r.layout.hangars_xy):
            geo = to_wgs84(np.asarray(r.layout.hangars_xy, float), problem.origin_lat_lon)
            for h, (lat, lon) in zip(d["hangars"], geo, strict=True):
                h["lat"], h["lon"] = float(lat), float(lon)
        layouts.append(d)
    if data.choose_k is not None:
        picks = [j for j, r in enumerate(results) if r.layout.k == data.choose_k]
        if not picks:
            raise InvalidInput(f"choose_k: no layout with k = {data.choose_k} was compared", "choose_k")
        return layouts, picks[0]
    best = choose(results)
    return layouts, None if best is None else results.index(best)


def apply_layout(
    session: Session, line_id: int, layout: dict[str, Any] | None, battery_sets: int
) -> list[int]:
    """Store a layout's hangars as the line's (flushed, not committed); returns their ids."""
    line = crud.get_or_404(session, Line, line_id, "line")
    if layout is None:
        raise InvalidInput("apply: no layout serves every tower; name one with choose_k", "apply")
    names = [f"{line.name[:180]} site {j}" for j in range(1, len(layout["hangars"]) + 1)]
    taken = session.scalars(select(Hangar.name).where(Hangar.name.in_(names))).all()
    if taken:
        raise Conflict(f"hangars {', '.join(taken)} exist: delete them to site line {line.id} again")
    created = []
    for name, h in zip(names, layout["hangars"], strict=True):
        hangar = Hangar(name=name, line_id=line.id, lat=h["lat"], lon=h["lon"], battery_sets=battery_sets)
        session.add(hangar)
        session.flush()
        created.append(hangar.id)
    return created


def site_line(
    session: Session, line_id: int, data: SitingRequest
) -> tuple[list[dict[str, Any]], int | None, list[int]]:
    """Site a line at once (the demo load): the compared layouts, the index of the chosen one, and the
    ids of the hangars created (flushed)."""
    layouts, chosen = layouts_of(siting_spec(session, line_id, data), data)
    if not data.apply:
        return layouts, chosen, []
    return layouts, chosen, apply_layout(session, line_id, _pick(layouts, chosen), data.battery_sets)


def _pick(layouts: list[dict[str, Any]], chosen: int | None) -> dict[str, Any] | None:
    return None if chosen is None else layouts[chosen]


def create_siting(
    session: Session, line_id: int, data: SitingRequest, queue: JobQueue, replica: str
) -> SitingRun:
    """Check the request, store the run with its planner input, queue its job once it is committed."""
    run = SitingRun(
        line_id=line_id,
        request=data.model_dump(mode="json"),
        spec=siting_spec(session, line_id, data),
        status=RunStatus.QUEUED,
        replica=replica,
    )
    session.add(run)
    crud.flush(session, "the siting run could not be stored")
    run_id = run.id
    after_commit(session, lambda: queue.site(run_id))
    return run


def get_siting(session: Session, siting_id: int) -> SitingRun:
    return crud.get_or_404(session, SitingRun, siting_id, "siting run")
