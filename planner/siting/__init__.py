"""Hangar siting (paper section II): towers in threes, group centres, k-means for each k, compared by
planning each layout; or a p-median / set-cover choice among a utility's candidate sites (HiGHS MILP).
Pure core; files are read in `planner.siting.io`."""

from planner.siting.compare import Layout, LayoutResult, choose, compare, plan_layout, sites_needed
from planner.siting.problem import SitingError, SitingProblem

__all__ = [
    "Layout",
    "LayoutResult",
    "SitingError",
    "SitingProblem",
    "choose",
    "compare",
    "plan_layout",
    "sites_needed",
]
