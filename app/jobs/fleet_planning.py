"""The planning job of a fleet plan (`app.services.fleet_plans`): plan the vehicles together, cut a
campaign's schedule into days, and store the fleet plan with one plan per vehicle of its first day.

Each vehicle's plan is the vehicle's sorties on the part of the instance it inspects (its towers, every
hangar, on the whole instance's plane), scored again by the evaluator: what the fleet solver called
feasible must be feasible sortie by sortie, or the fleet plan fails saying which.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from app.models import Hangar, Plan
from app.models.base import utcnow
from app.models.status import PlanStatus
from app.schemas.plan import FleetPart, FleetVehiclePart, PlanResult, SortieResult
from app.services.dispatches import build_flyable
from app.services.plan_views import stored_result
from app.services.plans import PLAN_SETTINGS
from planner import Instance, Weights, evaluate, parse_instance
from planner.fleet import solve_fleet, timetable
from planner.fleet.campaign import by_days
from planner.fleet.model import Fleet
from planner.geo import centroid
from planner.search import ProgressCallback, Stop


def planner_fleet_solve(
    instance: Instance,
    fleet: Fleet,
    weights: Weights,
    *,
    time_limit_s: float,
    max_iterations: int | None,
    seed: int,
    on_progress: ProgressCallback,
    campaign: dict[str, Any] | None,
) -> dict[str, Any]:
    """Plan the fleet and, for a campaign, cut its schedule into days; the outcome as JSON: `days` (each
    a list of sorties with their vehicle and times), the towers left, the figures and the reasons."""
    stop = Stop(time_limit_s=time_limit_s, max_iterations=max_iterations)
    planned = instance
    if campaign is not None and campaign["window_s"] < instance.uav.usable_s:
        # no sortie may outlast a day's window: planned as if a battery held no more than the window
        uav = instance.uav
        planned = replace(
            instance, uav=replace(uav, endurance_s=campaign["window_s"] / (1 - uav.reserve_fraction))
        )
    found = solve_fleet(planned, fleet, weights, stop, seed=seed, on_progress=on_progress)
    out: dict[str, Any] = {
        "runtime_s": found.runtime_s,
        "search_s": found.search_s,
        "first_feasible_s": found.first_feasible_s,
        "iterations": found.iterations,
        "objective": found.objective,
        "history": [{"time_s": t, "iteration": i, "objective": f} for t, i, f in found.history],
        "reasons": list(found.reasons),
        "days": [],
        "left": [],
    }
    if found.schedule is None:
        return out
    days = [found.schedule]
    if campaign is not None:
        index = {h: j for j, h in enumerate(instance.hangar_ids)}
        nodes = instance.node_index()
        routes = [
            [(index[s.from_hangar], index[s.to_hangar], tuple(nodes[t] for t in s.towers))
             for s in found.schedule.of(v)]
            for v in fleet.vehicle_ids
        ]  # fmt: skip
        try:
            cut = by_days(instance, fleet, routes, campaign["window_s"], len(campaign["dates"]), timetable,
                          campaign.get("sorties_per_day"))  # fmt: skip
        except ValueError as exc:
            out["reasons"] = [str(exc)]
            return out
        days = list(cut.schedules)
        out["left"] = [instance.tower_ids[t] for route in cut.left for _, _, towers in route for t in towers]
    out["days"] = [[s.to_dict() for s in day.sorties] for day in days]
    return out


def part_instance(instance: dict[str, Any], towers: list[str], start: str) -> dict[str, Any]:
    """The instance of one vehicle's part: its towers, every hangar, its start, and the whole instance's
    plane (its origin), with the surveyed legs between the nodes it keeps."""
    keep = set(towers)
    out = {**instance, "towers": [t for t in instance["towers"] if t["id"] in keep], "start_hangar": start}
    if instance.get("crs") == "wgs84" and "origin" not in instance:
        points = [*instance["towers"], *instance["hangars"]]
        lat, lon = (np.array([p[k] for p in points], dtype=float) for k in ("lat", "lon"))
        out["origin"] = list(centroid(lat, lon))
    if "terrain" in instance:
        names = keep | {h["id"] for h in instance["hangars"]}
        out["terrain"] = {
            "legs": [leg for leg in instance["terrain"]["legs"] if leg[0] in names and leg[1] in names]
        }
    return out


def store_fleet_result(
    session: Session, plan: Plan, raw: dict[str, Any], instance: dict[str, Any]
) -> dict[str, Any]:
    """Write the fleet plan's outcome and, when it has a schedule, each vehicle's plan of its first day
    (scored again by the evaluator and made flyable); returns the values of the fleet plan's final
    update (status, figures, result), which the caller writes."""
    weights = Weights(plan.alpha, plan.beta, plan.risk_term)  # type: ignore[arg-type]
    fleet = (plan.request or {})["fleet"]
    campaign = (plan.request or {}).get("campaign")
    inst = parse_instance(instance)
    uav = inst.uav
    days: list[list[dict[str, Any]]] = raw["days"]
    sorties = [
        SortieResult.model_validate({**s, "day": d, "reserve_left_s": uav.endurance_s - s["energy_s"]})
        for d, day in enumerate(days)
        for s in day
    ]
    names = {v["name"]: v for v in fleet["vehicles"]}
    parts: list[FleetVehiclePart] = []
    problems: list[str] = []
    rows = session.execute(select(Hangar.name, Hangar.id).where(Hangar.name.in_(list(fleet["hangars"]))))
    hangar_ids = {name: hangar_id for name, hangar_id in rows}
    for name, spec in names.items():
        mine = [s for s in days[0] if s["vehicle"] == name] if days else []
        plan_id = None
        if mine:
            child, why = _vehicle_plan(session, plan, spec, mine, instance, weights, hangar_ids)
            problems += why
            plan_id = None if child is None else child.id
        flown = [s for s in sorties if s.vehicle == name]
        parts.append(
            FleetVehiclePart(
                vehicle_id=spec["id"],
                vehicle=name,
                start=spec["start"],
                plan_id=plan_id,
                sorties=len(flown),
                towers=sum(len(s.towers) for s in flown),
                distance_m=sum(s.distance_m for s in flown),
                last_landing_s=max((s.land_s or 0.0 for s in flown), default=None),
            )
        )
    feasible = bool(days) and not problems
    reasons = list(raw["reasons"]) + problems
    makespan = max((s["land_s"] for s in days[-1]), default=0.0) if days else None
    result = PlanResult(
        route=[],
        sorties=sorties,
        distance_m=sum(s.distance_m for s in sorties) if days else None,
        risk_ratio_sum=None,
        risk_latency=None,
        objective=raw["objective"],
        alpha=weights.alpha,
        beta=weights.beta,
        risk_term=weights.risk_term,
        feasible=feasible,
        violations=reasons if not feasible else [],
        solver=plan.solver,
        seed=plan.seed,
        runtime_s=raw["runtime_s"],
        search_s=raw["search_s"],
        iterations=raw["iterations"],
        history=raw["history"],
        fleet=FleetPart(
            makespan_s=makespan,
            first_feasible_s=raw["first_feasible_s"],
            vehicles=parts,
            days=[] if campaign is None else campaign["dates"][: len(days)],
            left=raw["left"],
        ),
    )
    columns, stored = stored_result(result)
    if not feasible:
        reason = "no fleet plan: " + "; ".join(reasons or ["the planner found no schedule"])
        return {"status": PlanStatus.FAILED, "status_reason": reason, "result": stored, **columns}
    return {"status": PlanStatus.DONE, "result": stored, "progress": 1.0, **columns}


def _vehicle_plan(
    session: Session,
    fleet_plan: Plan,
    vehicle: dict[str, Any],
    sorties: list[dict[str, Any]],
    instance: dict[str, Any],
    weights: Weights,
    hangar_ids: dict[str, int],
) -> tuple[Plan | None, list[str]]:
    """One vehicle's plan of the fleet plan's first day, or the evaluator's objections to it."""
    towers = [t for s in sorties for t in s["towers"]]
    part = part_instance(instance, towers, sorties[0]["from"])
    route = [sorties[0]["from"]]
    for s in sorties:
        route += [*s["towers"], s["to"]]
    evaluation = evaluate(parse_instance(part), route, weights)
    if not evaluation.feasible:
        return None, [f"vehicle {vehicle['name']}: {v}" for v in evaluation.violations]
    out = evaluation.to_dict()
    for mine, s in zip(out["sorties"], sorties, strict=True):
        mine.update(vehicle=vehicle["name"], day=0, depart_s=s["depart_s"], land_s=s["land_s"])
    result = PlanResult.model_validate(
        {**out, "solver": fleet_plan.solver, "seed": fleet_plan.seed, "runtime_s": 0.0, "search_s": 0.0}
    )
    request = fleet_plan.request or {}
    child = Plan(
        **{name: getattr(fleet_plan, name) for name in PLAN_SETTINGS},
        start_hangar_id=hangar_ids[sorties[0]["from"]],
        request={
            "hangar_ids": request.get("hangar_ids"),
            "towers": towers,
            "wind": request.get("wind"),
            "vehicle_id": vehicle["id"],
        },
        instance=part,
        unassessed_towers=None,
        status=PlanStatus.DONE,
        progress=1.0,
        replica=fleet_plan.replica,
        fleet_plan_id=fleet_plan.id,
        campaign_id=fleet_plan.campaign_id,
        campaign_day=fleet_plan.campaign_day,
        started_at=utcnow(),
        finished_at=utcnow(),
    )
    columns, stored = stored_result(result)
    for k, v in columns.items():
        setattr(child, k, v)
    child.result = stored
    session.add(child)
    session.flush()
    child.mission = build_flyable(session, child.id, fleet_plan.line_id, result, part).to_dict()
    return child, []
