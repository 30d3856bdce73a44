"""A plan as the API shows it: its headline figures (`PlanMetrics`) read by the database from the one
stored result, so a list of plans never loads their routes, and its result and sorties typed."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.models import Plan
from app.schemas.plan import PlanMetrics, PlanPublic, PlanResult, PlanSummary, SortiePublic

_FIGURES = ("distance_m", "risk_ratio_sum", "risk_latency", "objective", "lower_bound_m", "gap")
_TIMES = ("runtime_s", "search_s")
_FLAGS = ("feasible", "proven_infeasible")


def _metric_columns() -> list[Any]:
    return [
        *(Plan.result[k].as_float().label(k) for k in (*_FIGURES, *_TIMES)),
        *(Plan.result[k].as_boolean().label(k) for k in _FLAGS),
        func.json_array_length(Plan.result["sorties"].as_json()).label("sorties"),
        Plan.request["after_dispatch_id"].as_integer().label("after_dispatch_id"),
        Plan.unassessed_towers.label("unassessed_towers"),
    ]


def metrics_of(session: Session, plans: Sequence[Plan]) -> dict[int, PlanMetrics]:
    """Each plan's headline figures, in one query."""
    if not plans:
        return {}
    rows = session.execute(select(Plan.id, *_metric_columns()).where(Plan.id.in_([p.id for p in plans])))
    out = {}
    for row in rows:
        m = dict(row._mapping)
        if m["feasible"] is None:  # no result yet (SQLite counts the sorties of none as 0)
            m["sorties"] = None
        out[m.pop("id")] = PlanMetrics(**m)
    return out


def _fields(plan: Plan, model: type[PlanSummary]) -> dict[str, Any]:
    return {name: getattr(plan, name) for name in model.model_fields if name not in ("metrics", "result")}


def summaries(session: Session, plans: Sequence[Plan]) -> list[PlanSummary]:
    metrics = metrics_of(session, plans)
    return [PlanSummary(**_fields(p, PlanSummary), metrics=metrics[p.id]) for p in plans]


def result_of(plan: Plan) -> PlanResult | None:
    """The plan's stored result, typed (None until its job stored one)."""
    return None if plan.result is None else PlanResult.model_validate(plan.result)


def public(session: Session, plan: Plan) -> PlanPublic:
    return PlanPublic(
        **_fields(plan, PlanPublic), metrics=metrics_of(session, [plan])[plan.id], result=result_of(plan)
    )


def sorties_of(plan: Plan) -> list[SortiePublic]:
    result = result_of(plan)
    sorties = [] if result is None else result.sorties
    return [SortiePublic(seq=k, **s.model_dump(by_alias=False)) for k, s in enumerate(sorties, start=1)]
