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
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.evaluate import Evaluation
from planner.model import Instance
from planner.objective import Weights
from planner.search import ProgressCallback, Stop
from planner.siting.cluster import kmeans_sites
from planner.siting.cover import min_cover, p_median
from planner.siting.groups import group_centres, group_in_threes
from planner.siting.islands import hangar_islands, split_islands
from planner.siting.problem import SitingError, SitingProblem
from planner.solve import solve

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
    """One layout, planned: the towers it cannot reach, and one plan per hangar island (see `islands`)."""

    layout: Layout
    out_of_reach: tuple[str, ...]
    plans: tuple[Evaluation, ...] = ()
    islands: tuple[tuple[str, ...], ...] = ()
    hangar_ids: tuple[str, ...] = ()
    note: str = ""
    failures: tuple[str, ...] = ()

    @property
    def feasible(self) -> bool | None:
        if self.failures:
            return False
        return all(ev.feasible for ev in self.plans) if self.plans else None

    @property
    def distance_m(self) -> float | None:
        return sum(ev.distance_m for ev in self.plans) if self.plans else None

    @property
    def departures(self) -> dict[str, int]:
        used = Counter(s.from_hangar for ev in self.plans for s in ev.sorties)
        return {h: used.get(h, 0) for h in self.hangar_ids}

    @property
    def serves_all(self) -> bool:
        """Every tower reached, one island (so one route flies it all), and that plan feasible."""
        return not self.out_of_reach and len(self.plans) == 1 and self.feasible is True

    def to_dict(self) -> dict[str, Any]:
        deps = self.departures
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
            "towers_planned": sum(len(s.towers) for ev in self.plans for s in ev.sorties),
            "distance_m": self.distance_m,
            "sorties": sum(len(ev.sorties) for ev in self.plans) if self.plans else None,
            "departures": deps,
            "hangars_used": sum(1 for v in deps.values() if v),
            "islands": [list(i) for i in self.islands],
            "feasible": self.feasible,
            "violations": [v for ev in self.plans for v in ev.violations],
            "planner_failures": list(self.failures),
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
    """Plan the towers this layout reaches, island by island, and report the rest as out of reach."""
    instance, out = problem.served_instance(layout.hangars_xy)
    missing = tuple(problem.tower_ids[i] for i in out)
    ids = tuple(f"H{j + 1}" for j in range(len(layout.hangars_xy)))
    if instance is None:
        return LayoutResult(layout, missing, hangar_ids=ids, note="no tower within reach of any hangar")
    parts = split_islands(instance)
    notes = []
    if missing:
        notes.append(f"{len(missing)} towers out of reach; plan covers the {instance.num_towers} others")
    if len(parts) > 1:
        notes.append(f"hangars form {len(parts)} islands no sortie connects: planned apart, a UAV each")
    plans, failures = [], []
    for part in parts:
        try:
            plans.append(planner(part))
        except (RuntimeError, ValueError) as exc:  # the planner gave up on this island: report, go on
            failures.append(f"island {', '.join(part.hangar_ids)} ({part.num_towers} towers): {exc}")
    return LayoutResult(
        layout,
        missing,
        plans=tuple(plans),
        islands=tuple(p.hangar_ids for p in parts),
        hangar_ids=instance.hangar_ids,
        note="; ".join(notes),
        failures=tuple(failures),
    )


def compare(
    problem: SitingProblem,
    ks: Sequence[int],
    planner: Planner,
    *,
    candidates: tuple[Sequence[str], np.ndarray] | None = None,
    seed: int = 0,
    on_layout: Callable[[int, int], None] | None = None,
) -> list[LayoutResult]:
    """Site and plan each k; every request problem (k too large, ...) is raised before any planning.
    `on_layout(i, k)` hears that the i-th layout (k hangars) is being planned."""
    if not ks or min(ks) < 1:
        raise SitingError(f"k values must be >= 1, got {list(ks)}")
    if candidates is None:
        layouts: list[Layout | SitingError] = list(kmeans_layouts(problem, ks, seed))
    else:
        layouts = candidate_layouts(problem, candidates[0], candidates[1], ks)
    results = []
    for i, (k, layout) in enumerate(zip(ks, layouts, strict=True)):
        if on_layout is not None:
            on_layout(i, k)
        if isinstance(layout, SitingError):
            results.append(
                LayoutResult(
                    Layout(k, "p-median over candidates", np.empty((0, 2))),
                    problem.tower_ids,
                    note=str(layout),
                )
            )
        else:
            results.append(plan_layout(problem, layout, planner))
    return results


def sites_needed(
    problem: SitingProblem, candidates: tuple[Sequence[str], np.ndarray] | None = None
) -> Layout:
    """The fewest hangars that reach every tower and form one island: starting from the set-cover minimum
    over the candidate sites (or the tower groups' centres when none are given), the p-median choice of k
    sites for k = minimum, minimum + 1, ... until its hangars are linked into one island."""
    if candidates is None:
        groups = group_in_threes(problem.xy)
        sites = group_centres(problem.xy, groups)
        ids: Sequence[str] = [f"centre of {'+'.join(problem.tower_ids[t] for t in g)}" for g in groups]
        method = "set cover + p-median, group centres"
    else:
        ids, sites = candidates
        method = "set cover + p-median, candidates"
    reach = problem.reachable(sites)
    cover = len(min_cover(reach, problem.tower_ids))
    dist = np.linalg.norm(problem.xy[:, None, :] - sites[None, :, :], axis=2)
    for k in range(cover, len(sites) + 1):
        chosen = p_median(dist, reach, k, problem.tower_ids)
        layout = Layout(k, method, sites[chosen], tuple(ids[j] for j in chosen))
        instance, out = problem.served_instance(layout.hangars_xy)
        if instance is not None and not len(out) and hangar_islands(instance).max() == 0:
            return layout
    raise SitingError(
        f"no choice of the {len(sites)} sites reaches every tower with hangars linked into one island"
    )


def choose(results: Sequence[LayoutResult]) -> LayoutResult | None:
    """The fewest hangars that serve every tower with a feasible plan; ties go to the shorter plan."""
    ok = [r for r in results if r.serves_all]
    return min(ok, key=lambda r: (r.layout.k, r.distance_m or 0.0)) if ok else None


def solver_planner(
    weights: Weights | None = None,
    time_limit_s: float = 3.0,
    seed: int = 0,
    solver: str = "hgs",
    on_progress: ProgressCallback | None = None,
) -> Planner:
    """The planner's `solve` with a modest time limit, as the judge of every layout; `on_progress` hears
    each search's progress."""
    stop = Stop(time_limit_s=time_limit_s)

    def plan(instance: Instance) -> Evaluation:
        result = solve(
            instance, weights or Weights(), stop, seed=seed, solver=solver, on_progress=on_progress
        )
        if result.evaluation is None:
            raise RuntimeError("; ".join(result.reasons))
        return result.evaluation

    return plan
