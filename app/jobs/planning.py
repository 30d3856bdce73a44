"""The planning job: run the planner on a plan's stored instance and store the outcome in one
transaction; and the recovery of jobs a stopped service, or a database outage, left behind.

The job holds no database connection while it plans. An outcome the database is unavailable to store is
handed back as `OutcomeNotStored`, for the job queue to store once the database is back."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Collection
from functools import partial
from typing import Any, Protocol

from pydantic import ValidationError
from sqlalchemy import select, update
from sqlalchemy.exc import DBAPIError, SQLAlchemyError
from sqlalchemy.orm import Session, sessionmaker

from app.db import database_unavailable
from app.errors import DomainError, InvalidInput
from app.jobs.fleet_planning import planner_fleet_solve, store_fleet_result
from app.models import Hangar, Plan
from app.models.base import utcnow
from app.models.status import PlanStatus
from app.schemas.plan import PlanResult
from app.services.dispatches import build_flyable
from app.services.fleet_plans import fleet_instance, fleet_of
from app.services.plan_views import stored_result
from app.services.plans import plan_instance
from app.services.terrain import survey_instance
from planner import Instance, Weights, evaluate, parse_instance
from planner.fleet import Fleet
from planner.solve import Stop, solve

log = logging.getLogger(__name__)

Progress = Callable[[float, float], bool]
# Writes a job's outcome in a session the caller commits; returns the plan's status after it
Outcome = Callable[[Session], str]


class OutcomeNotStored(Exception):
    """The database was unavailable for a job's last write; `write` makes it once the database is back."""

    def __init__(self, plan_id: int, write: Outcome):
        super().__init__(f"plan {plan_id}: the database is unavailable to store the job's outcome")
        self.plan_id = plan_id
        self.write = write

    def __reduce__(self) -> tuple[type[OutcomeNotStored], tuple[int, Outcome]]:
        # raised in a planning process, it is pickled back to the queue that keeps `write`
        return OutcomeNotStored, (self.plan_id, self.write)


class SolveFn(Protocol):
    """Plans an instance and returns the plan-result JSON of DESIGN.md; `on_progress` returning False
    stops it early."""

    def __call__(
        self,
        instance: Instance,
        weights: Weights,
        *,
        time_limit_s: float,
        max_iterations: int | None,
        seed: int,
        solver: str,
        on_progress: Progress,
    ) -> dict[str, Any]: ...


class FleetSolveFn(Protocol):
    """Plans a fleet (`app.jobs.fleet_planning.planner_fleet_solve`) and returns its outcome as JSON."""

    def __call__(
        self,
        instance: Instance,
        fleet: Fleet,
        weights: Weights,
        *,
        time_limit_s: float,
        max_iterations: int | None,
        seed: int,
        on_progress: Progress,
        campaign: dict[str, Any] | None,
    ) -> dict[str, Any]: ...


def planner_solve(
    instance: Instance,
    weights: Weights,
    *,
    time_limit_s: float,
    max_iterations: int | None,
    seed: int,
    solver: str,
    on_progress: Progress,
) -> dict[str, Any]:
    """`planner.solve.solve` behind `SolveFn`."""
    stop = Stop(time_limit_s=time_limit_s, max_iterations=max_iterations, max_stagnation=None)
    result = solve(instance, weights, stop, seed=seed, solver=solver, on_progress=on_progress)
    return dict(result.to_dict())


def _finish(session: Session, plan_id: int, **values: Any) -> str:
    """Move a running plan to a final state; returns that state, or "gone" if it was not running any more."""
    done = session.execute(
        update(Plan)
        .where(Plan.id == plan_id, Plan.status == PlanStatus.RUNNING)
        .values(finished_at=utcnow(), **values)
    )
    return str(values["status"]) if done.rowcount else "gone"  # type: ignore[attr-defined]


def fail_running(session: Session, plan_id: int, reason: str) -> str:
    """Fail a plan that is still running (its job was lost), saying why."""
    return _finish(session, plan_id, status=PlanStatus.FAILED, status_reason=reason)


def _requeue(session: Session, plan_id: int) -> str:
    """Put back a plan whose job could not load it (the sweep of `recover_plans` runs it again)."""
    session.execute(
        update(Plan)
        .where(Plan.id == plan_id, Plan.status == PlanStatus.RUNNING)
        .values(status=PlanStatus.QUEUED, started_at=None)
    )
    return PlanStatus.QUEUED


def _commit(sessions: sessionmaker[Session], write: Outcome) -> str:
    with sessions() as session:
        status = write(session)
        session.commit()
        return status


def store_outcome(sessions: sessionmaker[Session], plan_id: int, write: Outcome) -> str:
    """Write and commit a job's outcome; raises `OutcomeNotStored` while the database is unavailable.
    An outcome the database refuses (a value it cannot store) fails the plan, saying why."""
    try:
        return _commit(sessions, write)
    except SQLAlchemyError as exc:
        if database_unavailable(exc):
            raise OutcomeNotStored(plan_id, write) from exc
        log.exception("plan %s: the database refused its outcome", plan_id)
        why = str(exc.orig) if isinstance(exc, DBAPIError) else type(exc).__name__
    refused = partial(
        _finish,
        plan_id=plan_id,
        status=PlanStatus.FAILED,
        status_reason=f"the outcome could not be stored: {why}",
    )
    try:
        return _commit(sessions, refused)
    except SQLAlchemyError as exc:
        if database_unavailable(exc):
            raise OutcomeNotStored(plan_id, refused) from exc
        raise


def _claim(sessions: sessionmaker[Session], plan_id: int) -> str:
    """Move a queued plan to running; returns its status after (the one it had if it was not queued)."""
    with sessions() as session:
        started = session.execute(
            update(Plan)
            .where(Plan.id == plan_id, Plan.status == PlanStatus.QUEUED)
            .values(status=PlanStatus.RUNNING, started_at=utcnow())
        )
        session.commit()
        if started.rowcount:  # type: ignore[attr-defined]
            return PlanStatus.RUNNING
        status = session.scalar(select(Plan.status).where(Plan.id == plan_id))
        return status or "missing"


def run_plan(
    sessions: sessionmaker[Session],
    plan_id: int,
    stop: threading.Event,
    solve: SolveFn = planner_solve,
    progress_interval_s: float = 0.5,
    fleet_solve: FleetSolveFn = planner_fleet_solve,
) -> str:
    """Run one plan's job and return its final status (or the status it already had). While the
    database is unavailable, a job that cannot start leaves its plan queued ("queued") and one that
    cannot load it or store its outcome raises `OutcomeNotStored`; progress it cannot store is skipped."""
    try:
        status = _claim(sessions, plan_id)
    except SQLAlchemyError as exc:
        if not database_unavailable(exc):
            raise
        log.warning("plan %s left queued, the database is unavailable: %s", plan_id, exc)
        return PlanStatus.QUEUED
    if status != PlanStatus.RUNNING:
        return status
    last = 0.0
    cancelled = False
    progress_lost = False

    def on_progress(fraction: float, best: float) -> bool:
        nonlocal last, cancelled, progress_lost
        now = time.monotonic()
        if stop.is_set():
            cancelled = True
        elif now - last >= progress_interval_s:
            last = now
            try:
                with sessions() as s:
                    s.execute(
                        update(Plan)
                        .where(Plan.id == plan_id)
                        .values(progress=min(max(fraction, 0.0), 1.0), best_objective=best)
                    )
                    cancelled = bool(s.scalar(select(Plan.cancel_requested).where(Plan.id == plan_id)))
                    s.commit()
            except SQLAlchemyError as exc:
                if not database_unavailable(exc):
                    raise
                if not progress_lost:
                    log.warning("plan %s: progress not stored, the database is unavailable", plan_id)
                progress_lost = True
        return not cancelled

    outcome: Outcome
    try:
        try:
            plan = _built(sessions, plan_id)
        except DomainError as exc:
            reason = f"the line cannot be planned so: {exc.detail}"
            return store_outcome(
                sessions,
                plan_id,
                partial(_finish, plan_id=plan_id, status=PlanStatus.FAILED, status_reason=reason),
            )
        assert plan.instance is not None
        with sessions() as session:
            # over the line's DEM the legs are surveyed first; the plan keeps the instance it was made of
            instance = survey_instance(session, plan.line_id, plan.instance)
            # a ferried plan's instance starts where the vehicle stands; the towers are planned from the
            # start hangar, and the ferry put before them
            ferry = (plan.request or {}).get("ferry_from") is not None
            start = session.get_one(Hangar, plan.start_hangar_id).name if ferry else instance["start_hangar"]
        weights = Weights(plan.alpha, plan.beta, plan.risk_term)  # type: ignore[arg-type]
        request = plan.request or {}
        if request.get("fleet"):
            instance = fleet_instance(instance, request["fleet"])
            parsed = parse_instance(instance)
            raw = fleet_solve(
                parsed,
                fleet_of(parsed, request["fleet"]),
                weights,
                time_limit_s=plan.time_limit_s,
                max_iterations=plan.max_iterations,
                seed=plan.seed,
                on_progress=on_progress,
                campaign=request.get("campaign"),
            )
            fleet_outcome: Outcome = partial(_store_fleet, plan_id=plan_id, raw=raw, instance=instance)
            if cancelled or stop.is_set():
                reason = "cancelled on request while running"
                fleet_outcome = partial(
                    _finish, plan_id=plan_id, status=PlanStatus.CANCELLED, status_reason=reason
                )
            return store_outcome(sessions, plan_id, fleet_outcome)
        raw = solve(
            parse_instance({**instance, "start_hangar": start}),
            weights,
            time_limit_s=plan.time_limit_s,
            max_iterations=plan.max_iterations,
            seed=plan.seed,
            solver=plan.solver,
            on_progress=on_progress,
        )
        if ferry:
            raw = ferried(raw, parse_instance(instance), weights)
    except Exception as exc:
        if database_unavailable(exc):
            raise OutcomeNotStored(plan_id, partial(_requeue, plan_id=plan_id)) from exc
        log.exception("plan %s failed", plan_id)
        reason = f"the planner failed: {exc}"
        outcome = partial(_finish, plan_id=plan_id, status=PlanStatus.FAILED, status_reason=reason)
    else:
        if cancelled or stop.is_set():
            reason = "cancelled on request while running"
            outcome = partial(_finish, plan_id=plan_id, status=PlanStatus.CANCELLED, status_reason=reason)
        else:
            outcome = _result_outcome(plan, raw, instance)
    return store_outcome(sessions, plan_id, outcome)


def ferried(raw: dict[str, Any], instance: Instance, weights: Weights) -> dict[str, Any]:
    """A result planned from the start hangar with the ferry from the instance's start (where the
    vehicle stands) put first: an empty sortie, the route scored again by the evaluator (the ferry's
    distance and energy, its departure counted); the lower bound grows by the ferry's distance."""
    if not raw["route"]:
        return raw
    route = [instance.hangar_ids[instance.start], *raw["route"]]
    scored = evaluate(instance, route, weights).to_dict()
    out = {**raw, **scored}
    if raw.get("lower_bound_m") is not None and scored["distance_m"] > 0:
        out["lower_bound_m"] = raw["lower_bound_m"] + scored["sorties"][0]["distance_m"]
        out["gap"] = max(0.0, 1.0 - out["lower_bound_m"] / scored["distance_m"])
    return out


def _result_outcome(plan: Plan, raw: dict[str, Any], instance: dict[str, Any]) -> Outcome:
    """Store the planner's result, checked against the plan-result JSON (`PlanResult`): a result that
    does not match fails the plan, saying where."""
    try:
        result = PlanResult.model_validate(raw)
    except ValidationError as exc:
        log.error("plan %s: the planner's result does not match the plan-result JSON: %s", plan.id, exc)
        where = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in exc.errors()[:5])
        reason = f"the planner's result is malformed: {where}"
        return partial(_finish, plan_id=plan.id, status=PlanStatus.FAILED, status_reason=reason)
    return partial(_store_result, plan_id=plan.id, line_id=plan.line_id, result=result, instance=instance)


def _store_fleet(session: Session, plan_id: int, raw: dict[str, Any], instance: dict[str, Any]) -> str:
    """A fleet plan's outcome with its vehicles' plans, unless it stopped running meanwhile."""
    plan = session.get_one(Plan, plan_id)
    if plan.status != PlanStatus.RUNNING:
        return "gone"
    values = store_fleet_result(session, plan, raw, instance)
    return _finish(session, plan_id, instance=instance, **values)


def _built(sessions: sessionmaker[Session], plan_id: int) -> Plan:
    """The plan (detached), its planner instance built from the line now and stored with the count of
    unassessed towers, unless it has one (a plan queued again); `DomainError` says why it cannot be."""
    with sessions() as session:
        plan = session.get_one(Plan, plan_id)
        if plan.instance is None:
            plan.instance, plan.unassessed_towers = plan_instance(session, plan)
            session.commit()
        return plan


def _store_result(
    session: Session, plan_id: int, line_id: int, result: PlanResult, instance: dict[str, Any]
) -> str:
    """The result of a finished job, the instance it planned and, for a feasible one, the flyable plan
    built from them, written in one transaction. A job that found no route is `failed`, with the
    planner's reasons (a proof of infeasibility, or the search's failure)."""
    columns, stored = stored_result(result)
    if not result.route:
        verdict = "infeasible" if result.proven_infeasible else "no plan found"
        reason = f"{verdict}: " + "; ".join(result.violations or ["the planner found no route"])
        return _finish(
            session,
            plan_id,
            status=PlanStatus.FAILED,
            status_reason=reason,
            result=stored,
            instance=instance,
            **columns,
        )
    mission = None
    if result.feasible:
        try:
            mission = build_flyable(session, plan_id, line_id, result, instance).to_dict()
        except InvalidInput as exc:
            reason = f"the line changed while it was planned: {exc.detail}; plan it again"
            return _finish(
                session, plan_id, status=PlanStatus.FAILED, status_reason=reason, result=stored, **columns
            )
    return _finish(
        session,
        plan_id,
        status=PlanStatus.DONE,
        result=stored,
        **columns,
        mission=mission,
        progress=1.0,
        instance=instance,
    )


def recover_plans(
    session: Session,
    replica: str,
    alive: Callable[[], Collection[int]] = frozenset,
    at_restart: bool = True,
) -> list[int]:
    """This replica's plans without a live job: running ones are marked failed (their job died with the
    process, or ended without storing an outcome), queued ones are queued again; returns the ids to
    re-submit. `alive` (the plans that have a job) is asked after the plans are read, so that a job that
    starts meanwhile is never taken for lost. At a restart no job is alive yet."""
    rows = session.execute(
        select(Plan.id, Plan.status).where(
            Plan.replica == replica, Plan.status.in_((PlanStatus.RUNNING, PlanStatus.QUEUED))
        )
    ).all()
    if not rows:
        return []
    keep = alive()
    running = [plan_id for plan_id, status in rows if status == PlanStatus.RUNNING and plan_id not in keep]
    queued = [plan_id for plan_id, status in rows if status == PlanStatus.QUEUED and plan_id not in keep]
    now = utcnow().isoformat(timespec="seconds")
    if at_restart:
        lost = f"the service stopped while this job was running; found at restart {now}"
        again = f"queued again after a service restart at {now}"
    else:
        lost = f"this job ended without storing its outcome; found at {now}"
        again = f"queued again at {now}: its job was lost while the database was unavailable"
    if running:
        session.execute(
            update(Plan)
            .where(Plan.id.in_(running), Plan.status == PlanStatus.RUNNING)
            .values(
                status=PlanStatus.FAILED,
                finished_at=utcnow(),
                status_reason=f"interrupted: {lost}. Post the plan again to re-run it.",
            )
        )
    if queued:
        session.execute(
            update(Plan)
            .where(Plan.id.in_(queued), Plan.status == PlanStatus.QUEUED)
            .values(status_reason=again)
        )
    return queued
