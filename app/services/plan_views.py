"""A plan as the API shows it: its result put together from its two stored parts (the headline figures
in columns, the rest in `plans.result`), its headline figures (`PlanMetrics`) and its sorties."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from app.models import Plan
from app.schemas.plan import PlanMetrics, PlanPublic, PlanResult, PlanSummary, SortiePublic

FIGURES = (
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
"""The fields of `PlanResult` stored in columns of their own (`app.models.plan.Plan`)."""


def stored_result(result: PlanResult) -> tuple[dict[str, Any], dict[str, Any]]:
    """What a result is stored as: the values of its columns (its figures, how many sorties it has and
    how many towers they inspect) and the JSON of the rest."""
    data = result.model_dump(mode="json")
    columns = {name: data.pop(name) for name in FIGURES}
    columns["sortie_count"] = len(result.sorties)
    columns["tower_count"] = sum(len(s.towers) for s in result.sorties)
    return columns, data


def result_of(plan: Plan) -> PlanResult | None:
    """The plan's stored result, typed (None until its job stored one)."""
    if plan.result is None:
        return None
    return PlanResult.model_validate({**plan.result, **{name: getattr(plan, name) for name in FIGURES}})


def metrics_of(plan: Plan) -> PlanMetrics:
    return PlanMetrics(
        **{name: getattr(plan, name) for name in FIGURES},
        sorties=plan.sortie_count,
        towers=plan.tower_count,
        unassessed_towers=plan.unassessed_towers,
        after_dispatch_id=(plan.request or {}).get("after_dispatch_id"),
    )


def warnings_of(plan: Plan) -> list[str]:
    return list((plan.request or {}).get("warnings") or [])


def _fields(plan: Plan, model: type[PlanSummary]) -> dict[str, Any]:
    own = ("metrics", "result", "warnings", "vehicle_id", "fleet")
    fields = {n: getattr(plan, n) for n in model.model_fields if n not in own}
    request = plan.request or {}
    return {
        **fields,
        "warnings": warnings_of(plan),
        "vehicle_id": request.get("vehicle_id"),
        "fleet": "fleet" in request,
    }


def summaries(plans: Sequence[Plan]) -> list[PlanSummary]:
    return [PlanSummary(**_fields(p, PlanSummary), metrics=metrics_of(p)) for p in plans]


def public(plan: Plan) -> PlanPublic:
    return PlanPublic(**_fields(plan, PlanPublic), metrics=metrics_of(plan), result=result_of(plan))


def sorties_of(plan: Plan) -> list[SortiePublic]:
    result = result_of(plan)
    sorties = [] if result is None else result.sorties
    return [SortiePublic(seq=k, **s.model_dump(by_alias=False)) for k, s in enumerate(sorties, start=1)]
