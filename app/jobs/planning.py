"""The planning job: run the planner on a plan's stored instance and store the outcome in one
transaction; and the recovery of jobs a stopped service left behind."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

from sqlalchemy import select, update
from sqlalchemy.orm import Session, sessionmaker

from app.models import Plan, PlanSortie
from app.models.base import utcnow
from app.services.terrain import survey_instance
from planner import Instance, Weights, parse_instance
from planner.solve import Stop, solve

log = logging.getLogger(__name__)

Progress = Callable[[float, float], bool]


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


def _finish(session: Session, plan_id: int, **values: Any) -> bool:
    """Move a running plan to a final state; False if it was not running any more."""
    done = session.execute(
        update(Plan)
        .where(Plan.id == plan_id, Plan.status == "running")
        .values(finished_at=utcnow(), **values)
    )
    return bool(done.rowcount)  # type: ignore[attr-defined]


def run_plan(
    sessions: sessionmaker[Session],
    plan_id: int,
    stop: threading.Event,
    solve: SolveFn = planner_solve,
    progress_interval_s: float = 0.5,
) -> str:
    """Run one plan's job and return its final status (or the status it already had)."""
    with sessions() as session:
        started = session.execute(
            update(Plan)
            .where(Plan.id == plan_id, Plan.status == "queued")
            .values(status="running", started_at=utcnow())
        )
        session.commit()
        plan = session.get(Plan, plan_id)
        if plan is None:
            return "missing"
        if not started.rowcount:  # type: ignore[attr-defined]
            return plan.status
        last = 0.0
        cancelled = False

        def on_progress(fraction: float, best: float) -> bool:
            nonlocal last, cancelled
            now = time.monotonic()
            if stop.is_set():
                cancelled = True
            elif now - last >= progress_interval_s:
                last = now
                with sessions() as s:
                    s.execute(
                        update(Plan)
                        .where(Plan.id == plan_id)
                        .values(progress=min(max(fraction, 0.0), 1.0), best_objective=best)
                    )
                    cancelled = bool(s.scalar(select(Plan.cancel_requested).where(Plan.id == plan_id)))
                    s.commit()
            return not cancelled

        try:
            weights = Weights(plan.alpha, plan.beta, plan.risk_term)  # type: ignore[arg-type]
            # over the line's DEM the legs are surveyed first; the plan keeps the instance it was made of
            instance = survey_instance(session, plan.line_id, plan.instance)
            result = solve(
                parse_instance(instance),
                weights,
                time_limit_s=plan.time_limit_s,
                max_iterations=plan.max_iterations,
                seed=plan.seed,
                solver=plan.solver,
                on_progress=on_progress,
            )
        except Exception as exc:
            log.exception("plan %s failed", plan_id)
            _finish(session, plan_id, status="failed", status_reason=f"the planner failed: {exc}")
            session.commit()
            return "failed"
        if cancelled or stop.is_set():
            reason = getattr(stop, "reason", None) or "cancelled on request while running"
            status = "failed" if getattr(stop, "reason", None) else "cancelled"
            _finish(session, plan_id, status=status, status_reason=reason)
            session.commit()
            return status
        return _store_result(session, plan, result, instance)


def _store_result(session: Session, plan: Plan, result: dict[str, Any], instance: dict[str, Any]) -> str:
    """Result, metrics and sorties of a finished job and the instance it planned, written in one
    transaction. A job that found no route is `failed`, with the planner's reasons (a proof of
    infeasibility, or the search's failure)."""
    metrics = {
        **(plan.metrics or {}),
        **{
            k: result.get(k)
            for k in (
                "distance_m",
                "risk_ratio_sum",
                "risk_latency",
                "objective",
                "feasible",
                "proven_infeasible",
                "lower_bound_m",
                "gap",
                "runtime_s",
                "search_s",
            )
        },
        "sorties": len(result.get("sorties", [])),
    }
    if not result.get("route"):
        verdict = "infeasible" if result.get("proven_infeasible") else "no plan found"
        reason = f"{verdict}: " + "; ".join(result.get("violations") or ["the planner found no route"])
        done = _finish(
            session,
            plan.id,
            status="failed",
            status_reason=reason,
            result=result,
            metrics=metrics,
            instance=instance,
        )
        session.commit()
        return "failed" if done else "gone"
    done = _finish(
        session, plan.id, status="done", result=result, metrics=metrics, progress=1.0, instance=instance
    )
    if not done:
        session.rollback()
        return "gone"
    for k, s in enumerate(result.get("sorties", []), start=1):
        session.add(
            PlanSortie(
                plan_id=plan.id,
                seq=k,
                from_hangar=s["from"],
                to_hangar=s["to"],
                towers=list(s["towers"]),
                distance_m=s["distance_m"],
                energy_s=s["energy_s"],
                reserve_left_s=s["reserve_left_s"],
            )
        )
    session.commit()
    return "done"


def recover_plans(session: Session, runner: str) -> list[int]:
    """After a restart: this replica's running plans are marked failed (the job died with the process),
    its queued plans are queued again; returns the ids to re-submit."""
    now = utcnow()
    session.execute(
        update(Plan)
        .where(Plan.runner == runner, Plan.status == "running")
        .values(
            status="failed",
            finished_at=now,
            status_reason=(
                f"interrupted: the service stopped while this job was running; found at restart "
                f"{now.isoformat(timespec='seconds')}. Post the plan again to re-run it."
            ),
        )
    )
    queued = list(session.scalars(select(Plan.id).where(Plan.runner == runner, Plan.status == "queued")))
    if queued:
        session.execute(
            update(Plan)
            .where(Plan.id.in_(queued))
            .values(
                status_reason=f"queued again after a service restart at {now.isoformat(timespec='seconds')}"
            )
        )
    session.commit()
    return queued
