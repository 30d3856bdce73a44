"""Dispatches: turn a done plan into the missions `mission` flies, create, list, show, resume, abort,
pause and continue them (their state and events are kept by `app.services.dispatch_store`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from sqlalchemy import select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.db import after_commit
from app.errors import Conflict, InvalidInput
from app.models import Dispatch, DispatchEvent, Hangar, Plan, Tower, Vehicle
from app.models.base import utcnow
from app.models.status import DISPATCH_ACTIVE, DISPATCH_STOPPED, DispatchStatus, PlanStatus, VehicleState
from app.schemas.dispatch import DispatchCreate
from app.schemas.plan import PlanResult
from app.services import crud
from app.services.dispatch_store import set_status
from app.services.plan_views import result_of
from app.services.vehicle_state import AT_HANGAR_M
from mission.geodesy import distance_m
from mission.plan import GeoHangar, GeoSortie, GeoTower, MissionPlan, terrain_by_ids
from mission.plan import UavProfile as MissionUav
from mission.store import Step
from planner.flight import Flight, wind_vector


class DispatchRunner(Protocol):
    """Where dispatches fly: in the service (`app.jobs.dispatching.InProcessDispatchRunner`) or in the
    engine's dispatch workers (`app.jobs.engine.EngineDispatchRunner`)."""

    def start(self, dispatch_id: int) -> None: ...

    def abort(self, dispatch_id: int) -> None: ...

    def recover_on_start(self) -> list[int]: ...

    def shutdown(self) -> None: ...


def built(plan: Plan) -> dict[str, Any]:
    """The planner instance a plan's job built; 409 while its job has not started."""
    if plan.instance is None:
        raise Conflict(f"plan {plan.id} is {plan.status}: its instance is built when its job starts")
    return plan.instance


def _line_rows(
    session: Session, line_id: int, hangar_names: list[str]
) -> tuple[dict[str, Tower], dict[str, Hangar]]:
    """The line's towers by number (as the planner names them) and the named hangars by name."""
    towers = {str(t.number): t for t in session.scalars(select(Tower).where(Tower.line_id == line_id))}
    hangars = {h.name: h for h in session.scalars(select(Hangar).where(Hangar.name.in_(hangar_names)))}
    return towers, hangars


def build_flyable(
    session: Session, plan_id: int, line_id: int, result: PlanResult, instance: dict[str, Any]
) -> MissionPlan:
    """The flyable plan of a feasible result: its sorties over the instance's positions, with each
    tower's height and ground elevation and each hangar's pad elevation from the database, and the UAV,
    flight model, wind and terrain legs the planner priced it with. Built once, when the planning job
    stores the result (`plans.mission`); `InvalidInput` names a tower deleted from the line meanwhile."""
    towers_db, hangars_db = _line_rows(session, line_id, [h["id"] for h in instance["hangars"]])
    towers, hangars = {}, {}
    for t in instance["towers"]:
        row = towers_db.get(t["id"])
        if row is None:
            raise InvalidInput(f"tower {t['id']} was deleted from the line", "plan_id")
        towers[t["id"]] = GeoTower(
            t["id"], t["lat"], t["lon"], row.ground_elevation_m, row.height_m, t["inspect_s"]
        )
    for h in instance["hangars"]:
        pad = hangars_db.get(h["id"])
        hangars[h["id"]] = GeoHangar(
            h["id"],
            h["lat"],
            h["lon"],
            pad.elevation_m if pad else 0.0,
            pad.landing_target if pad else False,
        )
    sorties = tuple(
        GeoSortie(hangars[s.from_hangar], hangars[s.to_hangar], tuple(towers[t] for t in s.towers))
        for s in result.sorties
    )
    u, w = instance["uav"], instance.get("wind") or {"speed_mps": 0.0, "from_deg": 0.0}
    uav = MissionUav(u["cruise_speed_mps"], u["endurance_s"], u["reserve_fraction"])
    wind = wind_vector(w["speed_mps"], w["from_deg"])
    flight = Flight(**instance["flight"]) if "flight" in instance else Flight()
    surveyed = instance.get("terrain")
    legs = None if surveyed is None else terrain_by_ids(surveyed["legs"])
    return MissionPlan(f"plan {plan_id}", sorties, tuple(hangars.values()), uav, flight, wind, legs)


def flyable(plan: Plan) -> MissionPlan:
    """The flyable plan stored with a done plan, as it was built when the plan was made: what the
    planner priced is what flies. `InvalidInput` (plan_id) when there is none to fly."""
    if plan.status != PlanStatus.DONE:
        raise InvalidInput(
            f"plan_id: plan {plan.id} is {plan.status}; only a done plan can be flown", "plan_id"
        )
    if plan.mission is None and (plan.request or {}).get("fleet"):
        raise InvalidInput(
            f"plan_id: plan {plan.id} is a fleet plan: fly all its vehicles' plans with POST "
            f"/fleet-plans/{plan.id}/dispatches, or one of them (its result's fleet.vehicles) here",
            "plan_id",
        )
    if plan.mission is None:
        result = result_of(plan)
        why = "is not feasible" if result is None or not result.feasible else "was made before flyable plans"
        raise InvalidInput(f"plan_id: plan {plan.id} {why}: plan the line again", "plan_id")
    return MissionPlan.from_dict(plan.mission)


def changed_since(session: Session, line_id: int, mission: MissionPlan) -> list[str]:
    """What changed on the line since its flyable plan was built: towers deleted or with another ground
    elevation or height, hangars with another pad elevation (each named)."""
    rows, pads = _line_rows(session, line_id, [h.id for h in mission.hangars])
    changes = []
    for t in mission.towers:
        row = rows.get(t.id)
        if row is None:
            changes.append(f"tower {t.id} deleted")
        elif (row.ground_elevation_m, row.height_m) != (t.ground_elevation_m, t.height_m):
            changes.append(
                f"tower {t.id} ground {t.ground_elevation_m:g} -> {row.ground_elevation_m:g} m, "
                f"height {t.height_m:g} -> {row.height_m:g} m"
            )
    for h in mission.hangars:
        pad = pads.get(h.id)
        if pad is not None and pad.elevation_m != h.elevation_m:
            changes.append(f"hangar {h.id} pad {h.elevation_m:g} -> {pad.elevation_m:g} m")
    return changes


def _continued(session: Session, plan: Plan, from_start: bool) -> int | None:
    """The dispatch a new one of `plan` continues: the plan's latest, if it failed or was aborted with
    some sortie finished (None with `from_start`, or when there is none). A plan still being flown is
    refused: its towers would be flown twice."""
    latest = session.scalar(select(Dispatch).where(Dispatch.plan_id == plan.id).order_by(Dispatch.id.desc()))
    if latest is None:
        return None
    if latest.status in DISPATCH_ACTIVE:
        raise Conflict(f"plan {plan.id} is being flown by dispatch {latest.id} (vehicle {latest.vehicle_id})")
    done = latest.state is not None and Step.DONE in latest.state.get("steps", [])
    if from_start or latest.status not in DISPATCH_STOPPED or not done:
        return None
    return latest.id


def check_departure(session: Session, vehicle: Vehicle, plan: Plan, mission: MissionPlan, first: int) -> None:
    """A vehicle flies a plan only from where it stands: docked (or charging) in the hangar its first
    sortie to fly (`first`, 0-based) departs from; otherwise 409 naming where it stands, where the plan
    starts, and the fixes."""
    v = vehicle.id
    if vehicle.state == VehicleState.FLYING:
        busy = session.scalar(
            select(Dispatch.id).where(Dispatch.vehicle_id == v, Dispatch.status.in_(DISPATCH_ACTIVE))
        )
        raise Conflict(f"vehicle_id: vehicle {v} is flying" + (f" dispatch {busy}" if busy else ""))
    if vehicle.state == VehicleState.UNAVAILABLE:
        raise Conflict(
            f"vehicle_id: vehicle {v} is unavailable (out of service, its link lost, or stopped outside a "
            f"hangar): once it stands in a hangar, ready, say so (PATCH /vehicles/{v} with state docked and "
            "its hangar_id)"
        )
    departs = mission.sorties[first].from_hangar
    start = session.scalar(select(Hangar.id).where(Hangar.name == departs.id))
    stands = None if vehicle.hangar_id is None else session.get(Hangar, vehicle.hangar_id)
    if stands is not None and stands.id == start:
        return
    sortie = "" if first == 0 else f" (its sortie {first + 1}, where the last dispatch stopped)"
    where = "in no hangar" if stands is None else f"in hangar {stands.id} ('{stands.name}')"
    away = _away_m(vehicle, stands, departs)
    if away is not None and away > FERRY_MAX_M:
        fixes = (
            f"no battery flies that far: dispatch a vehicle standing on the plan's line, or bring this one "
            f"to hangar {start} and say so (PATCH /vehicles/{v} with hangar_id {start})"
        )
    elif stands is not None:
        fixes = (
            f"plan again from there (POST /plans with vehicle_id {v}), or plan with ferry (POST /plans with "
            f"vehicle_id {v}, start_hangar_id {start} and ferry true) to fly it to hangar {start} first"
        )
    else:
        fixes = f"place it (PATCH /vehicles/{v} with hangar_id)"
    distance = "" if away is None else f", {distance_text(away)} away"
    raise Conflict(
        f"vehicle_id: vehicle {v} stands {where}, but plan {plan.id} starts{sortie} from hangar {start} "
        f"('{departs.id}'){distance}: {fixes}"
    )


FERRY_MAX_M = 100_000.0
"""Farther than this from a plan's start a vehicle is told that no ferry can bring it there: no
inspection quadrotor flies 100 km on one battery."""


def _away_m(vehicle: Vehicle, stands: Hangar | None, departs: GeoHangar) -> float | None:
    """How far from the plan's start the vehicle is, in metres (from its hangar, else its last reported
    position); None when nothing says where it is."""
    if stands is not None:
        lat, lon = stands.lat, stands.lon
    elif vehicle.position is not None:
        lat, lon = vehicle.position["lat_deg"], vehicle.position["lon_deg"]
    else:
        return None
    return distance_m(lat, lon, departs.lat_deg, departs.lon_deg)


def distance_text(metres: float) -> str:
    """A distance as a dispatcher reads it: "850 m", "12.4 km", "9,412 km"."""
    if metres < 1000:
        return f"{metres:.0f} m"
    return f"{metres / 1000:.1f} km" if metres < 100_000 else f"{metres / 1000:,.0f} km"


def _flush_active(session: Session, vehicle_id: int, otherwise: str) -> None:
    """Flush a dispatch made active; the database refuses a second active dispatch of the vehicle
    (`uq_dispatches_active_vehicle`, whichever replica inserts it): 409 naming the one that flies, or
    `otherwise` for the other constraint that can refuse it."""
    try:
        session.flush()
    except IntegrityError:
        session.rollback()
        busy = session.scalar(
            select(Dispatch.id).where(Dispatch.vehicle_id == vehicle_id, Dispatch.status.in_(DISPATCH_ACTIVE))
        )
        raise Conflict(f"vehicle {vehicle_id} is flying dispatch {busy}" if busy else otherwise) from None


def create_dispatch(session: Session, data: DispatchCreate, runner: DispatchRunner, replica: str) -> Dispatch:
    """Check the plan can be flown and the vehicle is free and stands where the plan starts
    (`check_departure`), store the dispatch, and start it; it continues the plan's latest dispatch if
    that one stopped part-way (`_continued`). It starts once it is committed."""
    plan = session.get(Plan, data.plan_id)
    if plan is None:
        raise InvalidInput(f"plan_id: plan {data.plan_id} does not exist", "plan_id")
    vehicle = session.get(Vehicle, data.vehicle_id)
    if vehicle is None:
        raise InvalidInput(f"vehicle_id: vehicle {data.vehicle_id} does not exist", "vehicle_id")
    mission = flyable(plan)
    changes = changed_since(session, plan.line_id, mission)
    if changes:
        raise InvalidInput(
            f"plan_id: the line changed since plan {plan.id} was made ({'; '.join(changes[:5])}"
            f"{f'; {len(changes) - 5} more' if len(changes) > 5 else ''}): plan it again",
            "plan_id",
        )
    continues = _continued(session, plan, data.from_start)
    earlier = None if continues is None else session.get(Dispatch, continues)
    steps = [] if earlier is None or earlier.state is None else earlier.state["steps"]
    check_departure(
        session, vehicle, plan, mission, next((k for k, s in enumerate(steps) if s != Step.DONE), 0)
    )
    dispatch = Dispatch(
        plan_id=plan.id,
        vehicle_id=data.vehicle_id,
        status=DispatchStatus.PENDING,
        replica=replica,
        continues_id=continues,
    )
    session.add(dispatch)
    _flush_active(
        session, data.vehicle_id, f"dispatch {continues} of plan {plan.id} was continued by another"
    )
    dispatch_id = dispatch.id
    after_commit(session, lambda: runner.start(dispatch_id))
    return dispatch


@dataclass(frozen=True)
class Left:
    """What a dispatch left: the tower numbers it did not inspect, and the hangar its vehicle last
    stood in (None: it did not land at one, or never reported)."""

    towers: list[str]
    hangar: str | None


def left_by(session: Session, dispatch_id: int, line_id: int, need_hangar: bool) -> Left:
    """The towers ended dispatch `dispatch_id` of a plan of line `line_id` left, and where its vehicle
    stands (`need_hangar`: it must stand in a hangar of its plan)."""
    field = "after_dispatch_id"
    dispatch = session.get(Dispatch, dispatch_id)
    if dispatch is None:
        raise InvalidInput(f"{field}: dispatch {dispatch_id} does not exist", field)
    plan = session.get(Plan, dispatch.plan_id)
    assert plan is not None  # plans.id is referenced ON DELETE RESTRICT
    if plan.line_id != line_id:
        raise InvalidInput(
            f"{field}: dispatch {dispatch_id} flew line {plan.line_id}, not line {line_id}", field
        )
    if dispatch.status not in DISPATCH_STOPPED:
        raise InvalidInput(
            f"{field}: dispatch {dispatch_id} is {dispatch.status}; only what a failed or aborted dispatch "
            "left can be planned",
            field,
        )
    inspected = set((dispatch.state or {}).get("inspected", []))
    instance = built(plan)
    towers = [t["id"] for t in instance["towers"] if t["id"] not in inspected]
    if not towers:
        raise InvalidInput(f"{field}: dispatch {dispatch_id} inspected every tower of its plan", field)
    t = dispatch.telemetry
    hangar, where = None, "never reported where it stands"
    if t is not None:
        d, nearest = min(
            (distance_m(t["latitude_deg"], t["longitude_deg"], h["lat"], h["lon"]), h["id"])
            for h in instance["hangars"]
        )
        hangar = nearest if d <= AT_HANGAR_M and t["landed_state"] == "ON_GROUND" else None
        where = (
            f"last stood {d:.0f} m from hangar '{nearest}' ({t['landed_state'].lower().replace('_', ' ')})"
        )
    if need_hangar and hangar is None:
        raise InvalidInput(
            f"{field}: the vehicle of dispatch {dispatch_id} {where}, in no hangar: name start_hangar_id",
            field,
        )
    return Left(towers, hangar)


def list_dispatches(
    session: Session, offset: int, limit: int, plan_id: int | None, vehicle_id: int | None, status: str | None
) -> tuple[Sequence[Dispatch], int]:
    stmt = select(Dispatch).order_by(Dispatch.id.desc())
    if plan_id is not None:
        stmt = stmt.where(Dispatch.plan_id == plan_id)
    if vehicle_id is not None:
        stmt = stmt.where(Dispatch.vehicle_id == vehicle_id)
    if status is not None:
        stmt = stmt.where(Dispatch.status == status)
    return crud.page(session, stmt, offset, limit)


def get_dispatch(session: Session, dispatch_id: int) -> Dispatch:
    return crud.get_or_404(session, Dispatch, dispatch_id, "dispatch")


def list_events(
    session: Session, dispatch_id: int, offset: int, limit: int
) -> tuple[Sequence[DispatchEvent], int]:
    get_dispatch(session, dispatch_id)
    stmt = select(DispatchEvent).where(DispatchEvent.dispatch_id == dispatch_id).order_by(DispatchEvent.id)
    return crud.page(session, stmt, offset, limit)


def resume_dispatch(session: Session, dispatch_id: int, runner: DispatchRunner, replica: str) -> Dispatch:
    """Fly the sorties a failed dispatch left: it resumes from its stored steps (a finished sortie is
    never flown again), on this replica. The plan must still be flyable and the vehicle free."""
    dispatch = get_dispatch(session, dispatch_id)
    if dispatch.status != DispatchStatus.FAILED:
        raise Conflict(f"dispatch {dispatch_id} is {dispatch.status}; only a failed dispatch can be resumed")
    newer = session.scalar(
        select(Dispatch.id).where(Dispatch.plan_id == dispatch.plan_id, Dispatch.id > dispatch_id).limit(1)
    )
    if newer is not None:
        raise Conflict(
            f"dispatch {dispatch_id} cannot be resumed: plan {dispatch.plan_id} was dispatched again since "
            f"(dispatch {newer}); resume or continue that one"
        )
    plan = session.get(Plan, dispatch.plan_id)
    assert plan is not None  # plans.id is referenced ON DELETE RESTRICT
    try:
        flyable(plan)  # the plan it flies, as it was made (a line changed since does not change it)
    except InvalidInput as exc:
        raise Conflict(f"dispatch {dispatch_id} cannot be resumed: {exc.detail}") from None
    # an abort asked before it failed is no abort of the resumed one
    set_status(
        session,
        dispatch.id,
        DispatchStatus.PENDING,
        None,
        replica=replica,
        abort_requested_at=None,
        pause_requested_at=None,
    )
    _flush_active(session, dispatch.vehicle_id, f"dispatch {dispatch_id} cannot be resumed now")
    after_commit(session, lambda: runner.start(dispatch_id))
    return dispatch


def abort_dispatch(session: Session, dispatch_id: int, runner: DispatchRunner) -> Dispatch:
    """Ask the dispatch to abort, through the database (`abort_requested_at`): whichever replica flies
    it sees that and lands the vehicle; this replica's runner is told too, once that is committed."""
    dispatch = get_dispatch(session, dispatch_id)
    if dispatch.status not in DISPATCH_ACTIVE:
        raise Conflict(f"dispatch {dispatch_id} is already {dispatch.status}")
    session.execute(
        update(Dispatch)
        .where(Dispatch.id == dispatch_id, Dispatch.abort_requested_at.is_(None))
        .values(abort_requested_at=utcnow())
    )
    after_commit(session, lambda: runner.abort(dispatch_id))
    return dispatch


def pause_dispatch(session: Session, dispatch_id: int) -> Dispatch:
    """Ask a flying dispatch to hold its vehicle where it is, through the database
    (`pause_requested_at`), as an abort: the replica flying it puts the vehicle in Hold and makes the
    dispatch paused. 409 unless its vehicle is in the air on a sortie, or when a pause is asked already."""
    dispatch = get_dispatch(session, dispatch_id)
    if dispatch.status not in (DispatchStatus.RUNNING, DispatchStatus.PAUSED):
        words = {DispatchStatus.HELD: "held on the ground", DispatchStatus.LINK_LOST: "out of contact"}
        raise Conflict(
            f"dispatch {dispatch_id} is {words.get(DispatchStatus(dispatch.status), dispatch.status)}: "
            "only a flying dispatch can be paused"
        )
    if dispatch.pause_requested_at is not None:
        raise Conflict(
            f"dispatch {dispatch_id} is paused already: continue it (POST /dispatches/{dispatch_id}/continue)"
        )
    if dispatch.status == DispatchStatus.PAUSED:
        raise Conflict(f"dispatch {dispatch_id} is being continued: pause it again once it flies on")
    if dispatch.abort_requested_at is not None:
        raise Conflict(f"dispatch {dispatch_id} is being aborted: it cannot be paused")
    steps = (dispatch.state or {}).get("steps", [])
    k = next((k for k, step in enumerate(steps) if step != Step.DONE), None)
    if k is None or steps[k] != Step.AIRBORNE:
        where = "between sorties" if k is None or steps[k] in (Step.PENDING, Step.LANDED) else "taking off"
        raise Conflict(
            f"dispatch {dispatch_id} is not flying now ({where}): a pause holds a vehicle in the air"
        )
    session.execute(
        update(Dispatch)
        .where(Dispatch.id == dispatch_id, Dispatch.pause_requested_at.is_(None))
        .values(pause_requested_at=utcnow())
    )
    session.refresh(dispatch)
    return dispatch


def continue_dispatch(session: Session, dispatch_id: int) -> Dispatch:
    """Ask a paused dispatch to fly its mission on from where it paused (`pause_requested_at` cleared;
    the replica flying it switches the vehicle back to its mission). 409 unless it is paused, or when
    it is being aborted."""
    dispatch = get_dispatch(session, dispatch_id)
    if dispatch.status not in DISPATCH_ACTIVE or dispatch.pause_requested_at is None:
        raise Conflict(
            f"dispatch {dispatch_id} is {dispatch.status}, not paused: there is nothing to continue"
        )
    if dispatch.abort_requested_at is not None:
        raise Conflict(f"dispatch {dispatch_id} is being aborted: it lands at the nearest hangar instead")
    session.execute(update(Dispatch).where(Dispatch.id == dispatch_id).values(pause_requested_at=None))
    session.refresh(dispatch)
    return dispatch
