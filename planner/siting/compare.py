"""Compare hangar layouts by what matters: plan the route for each and report its cost and its gaps.

For each k, hangars come from k-means on the tower groups' centres (paper section II) or, when a utility
gives candidate sites, from the p-median MILP over them. Each layout is then planned with the planner on the
towers it can reach, and reported: towers out of reach, total distance, sorties, departures per hangar,
feasibility. `sites_needed` finds the fewest hangars that reach every tower (set cover over the candidates,
or over the group centres when there are none).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.evaluate import Evaluation
from planner.model import Instance
from planner.siting.cluster import kmeans_sites
from planner.siting.cover import min_cover, p_median
from planner.siting.groups import group_centres, group_in_threes
from planner.siting.problem import SitingError, SitingProblem

Planner = Callable[[Instance], Evaluation]


@dataclass(frozen=True)
class Layout:
    """k hangar positions (local metres) and how they were found."""

    k: int
    method: str
    hangars_xy: np.ndarray
    candidate_ids: tuple[str, ...] = ()


@dataclass(frozen=True)
class LayoutResult:
    """One layout, planned: the towers it cannot reach and the plan of the ones it can."""

    layout: Layout
    out_of_reach: tuple[str, ...]
    evaluation: Evaluation | None
    hangar_ids: tuple[str, ...] = ()
    note: str = ""
    departures: dict[str, int] = field(default_factory=dict)

    @property
    def serves_all(self) -> bool:
        return not self.out_of_reach and self.evaluation is not None and self.evaluation.feasible

    def to_dict(self) -> dict[str, Any]:
        ev = self.evaluation
        return {
            "k": self.layout.k,
            "method": self.layout.method,
            "hangars": [
                {
                    "id": h,
                    "x": float(p[0]),
                    "y": float(p[1]),
                    **({"candidate": self.layout.candidate_ids[j]} if self.layout.candidate_ids else {}),
                }
                for j, (h, p) in enumerate(zip(self.hangar_ids, self.layout.hangars_xy, strict=True))
            ],
            "towers_out_of_reach": list(self.out_of_reach),
            "towers_planned": 0 if ev is None else sum(len(s.towers) for s in ev.sorties),
            "distance_m": None if ev is None else ev.distance_m,
            "sorties": None if ev is None else len(ev.sorties),
            "departures": dict(self.departures),
            "hangars_used": sum(1 for v in self.departures.values() if v),
            "feasible": None if ev is None else ev.feasible,
            "violations": [] if ev is None else list(ev.violations),
            "serves_all": self.serves_all,
            "note": self.note,
        }


def kmeans_layouts(problem: SitingProblem, ks: Sequence[int], seed: int = 0) -> list[Layout]:
    """Paper steps 1-5: groups of three, their centres, k-means for each k."""
    groups = group_in_threes(problem.xy)
    centres = group_centres(problem.xy, groups)
    weights = np.array([len(g) for g in groups], dtype=float)
    distinct = len(np.unique(centres, axis=0))
    too_big = [k for k in ks if k > distinct]
    if too_big:
        raise SitingError(
            f"k={max(too_big)} is larger than the number of tower groups ({distinct} distinct "
            f"centres of {problem.num_towers} towers in threes); use k <= {distinct}"
        )
    return [Layout(k, "k-means", kmeans_sites(centres, weights, k, seed)) for k in ks]


def candidate_layouts(
    problem: SitingProblem, ids: Sequence[str], sites_xy: np.ndarray, ks: Sequence[int]
) -> list[Layout | SitingError]:
    """For each k, the p-median choice of k candidate sites (or why there is none)."""
    if max(ks) > len(ids):
        raise SitingError(f"k={max(ks)} is larger than the number of candidate sites ({len(ids)})")
    reach = problem.reachable(sites_xy)
    dist = np.linalg.norm(problem.xy[:, None, :] - np.asarray(sites_xy)[None, :, :], axis=2)
    out: list[Layout | SitingError] = []
    for k in ks:
        try:
            chosen = p_median(dist, reach, k, problem.tower_ids)
        except SitingError as exc:
            out.append(exc)
            continue
        out.append(
            Layout(k, "p-median over candidates", np.asarray(sites_xy)[chosen], tuple(ids[j] for j in chosen))
        )
    return out


def plan_layout(problem: SitingProblem, layout: Layout, planner: Planner) -> LayoutResult:
    """Plan the towers this layout reaches and report the rest as out of reach."""
    instance, out = problem.served_instance(layout.hangars_xy)
    missing = tuple(problem.tower_ids[i] for i in out)
    if instance is None:
        return LayoutResult(layout, missing, None, note="no tower within reach of any hangar")
    ev = planner(instance)
    used = Counter(s.from_hangar for s in ev.sorties)
    return LayoutResult(
        layout,
        missing,
        ev,
        hangar_ids=instance.hangar_ids,
        departures={h: used.get(h, 0) for h in instance.hangar_ids},
        note=f"plan covers the {instance.num_towers} reachable towers only" if missing else "",
    )


def compare(
    problem: SitingProblem,
    ks: Sequence[int],
    planner: Planner,
    *,
    candidates: tuple[Sequence[str], np.ndarray] | None = None,
    seed: int = 0,
) -> list[LayoutResult]:
    """Site and plan each k; every request problem (k too large, ...) is raised before any planning."""
    if not ks or min(ks) < 1:
        raise SitingError(f"k values must be >= 1, got {list(ks)}")
    if candidates is None:
        layouts: list[Layout | SitingError] = list(kmeans_layouts(problem, ks, seed))
    else:
        layouts = candidate_layouts(problem, candidates[0], candidates[1], ks)
    results = []
    for k, layout in zip(ks, layouts, strict=True):
        if isinstance(layout, SitingError):
            results.append(
                LayoutResult(
                    Layout(k, "p-median over candidates", np.empty((0, 2))),
                    problem.tower_ids,
                    None,
                    note=str(layout),
                )
            )
        else:
            results.append(plan_layout(problem, layout, planner))
    return results


def sites_needed(
    problem: SitingProblem, candidates: tuple[Sequence[str], np.ndarray] | None = None
) -> Layout:
    """The fewest hangars that reach every tower: set cover over the candidate sites, or over the tower
    groups' centres when none are given; among equally few, the p-median choice (least distance)."""
    if candidates is None:
        groups = group_in_threes(problem.xy)
        sites = group_centres(problem.xy, groups)
        ids: Sequence[str] = [f"centre of {','.join(problem.tower_ids[t] for t in g)}" for g in groups]
        method = "set cover over group centres"
    else:
        ids, sites = candidates
        method = "set cover over candidates"
    reach = problem.reachable(sites)
    k = len(min_cover(reach, problem.tower_ids))
    dist = np.linalg.norm(problem.xy[:, None, :] - sites[None, :, :], axis=2)
    chosen = p_median(dist, reach, k, problem.tower_ids)
    return Layout(k, method, sites[chosen], tuple(ids[j] for j in chosen))


def choose(results: Sequence[LayoutResult]) -> LayoutResult | None:
    """The fewest hangars that serve every tower with a feasible plan; ties go to the shorter plan."""
    ok = [r for r in results if r.serves_all and r.evaluation is not None]
    if not ok:
        return None
    return min(ok, key=lambda r: (r.layout.k, r.evaluation.distance_m if r.evaluation else 0.0))
