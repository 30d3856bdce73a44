"""The hangar MILPs (highspy): set cover for the fewest hangars, p-median for the best k of them."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.siting.cover import min_cover, p_median
from planner.siting.problem import SitingError

IDS = ("a", "b", "c", "d")
# four towers in a row; site 0 reaches a,b; site 1 reaches b,c; site 2 reaches c,d
REACH = np.array([[1, 0, 0], [1, 1, 0], [0, 1, 1], [0, 0, 1]], dtype=bool)
DIST = np.array([[1, 9, 9], [2, 1, 9], [9, 1, 2], [9, 9, 1]], dtype=float)


def test_set_cover_is_minimal() -> None:
    """Sites 0 and 2 together reach all four towers; no single site does."""
    assert min_cover(REACH, IDS).tolist() == [0, 2]


def test_p_median_picks_the_cheapest_feasible_sites() -> None:
    """With k=3 all sites open; with k=2 the only covering pair is chosen."""
    assert p_median(DIST, REACH, 2, IDS).tolist() == [0, 2]
    assert p_median(DIST, REACH, 3, IDS).tolist() == [0, 1, 2]


def test_too_few_sites_says_how_many_are_needed() -> None:
    """k=1 cannot reach every tower: the error says at least 2 are needed."""
    with pytest.raises(SitingError, match="at least 2 are needed"):
        p_median(DIST, REACH, 1, IDS)


def test_tower_no_site_reaches_is_named() -> None:
    """A tower that no candidate can reach is named."""
    reach = REACH.copy()
    reach[3] = False
    with pytest.raises(SitingError, match="'d'"):
        min_cover(reach, IDS)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_p_median_matches_brute_force(seed: int) -> None:
    """On small random instances the MILP's cost equals the best over all k-subsets that cover."""
    rng = np.random.default_rng(seed)
    towers, sites = rng.uniform(0, 10, (7, 2)), rng.uniform(0, 10, (5, 2))
    dist = np.linalg.norm(towers[:, None] - sites[None], axis=2)
    reach = dist <= 6.0
    reach[np.arange(7), dist.argmin(axis=1)] = True  # every tower has some site
    ids = tuple(str(i) for i in range(7))
    k = int(rng.integers(1, 6))

    def cost(subset: tuple[int, ...]) -> float:
        d = np.where(reach[:, subset], dist[:, subset], np.inf).min(axis=1)
        return float(2 * d.sum())

    feasible = [s for s in itertools.combinations(range(5), k) if np.isfinite(cost(s))]
    if not feasible:
        with pytest.raises(SitingError):
            p_median(dist, reach, k, ids)
        return
    chosen = tuple(int(j) for j in p_median(dist, reach, k, ids))
    assert len(chosen) == k
    assert cost(chosen) == pytest.approx(min(cost(s) for s in feasible), rel=1e-6)
