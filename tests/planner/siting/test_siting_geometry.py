"""Tower groups of three, their centres, k-means sites, and reach: the geometry of paper section II."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.siting.cluster import kmeans_sites
from planner.siting.groups import group_centre, group_centres, group_in_threes
from planner.siting.io import parse_siting, read_siting
from planner.siting.problem import SitingError

PAPER20 = Path(__file__).parents[3] / "planner" / "instances" / "paper20.json"


def test_circumcentre_is_equidistant() -> None:
    """A triangle's centre is its circumcentre: equally far from the three towers."""
    pts = np.array([[0.0, 0.0], [400.0, 0.0], [100.0, 300.0]])
    c = group_centre(pts)
    d = np.linalg.norm(pts - c, axis=1)
    assert d == pytest.approx([d[0]] * 3)


@pytest.mark.parametrize(
    "pts",
    [
        [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]],  # exactly collinear
        [[0.0, 0.0], [300.0, 2.0], [600.0, 0.0]],  # a straight line of towers, slightly bent
    ],
)
def test_collinear_towers_take_the_centroid(pts: list) -> None:
    """Collinear or nearly collinear towers (largest angle > 150 degrees) take the centroid."""
    p = np.array(pts)
    assert group_centre(p) == pytest.approx(p.mean(axis=0))


def test_pairs_and_singles_take_their_mean() -> None:
    """A group of two is centred at its midpoint, a lone tower at itself."""
    assert group_centre(np.array([[0.0, 0.0], [2.0, 4.0]])) == pytest.approx([1.0, 2.0])
    assert group_centre(np.array([[5.0, 7.0]])) == pytest.approx([5.0, 7.0])


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.floats(-5e3, 5e3), st.floats(-5e3, 5e3)), min_size=1, max_size=40))
def test_groups_partition_the_towers(points: list) -> None:
    """Every tower is in exactly one group; all groups have three towers but possibly the last."""
    xy = np.array(points, dtype=float)
    groups = group_in_threes(xy)
    flat = sorted(itertools.chain.from_iterable(groups))
    assert flat == list(range(len(xy)))
    sizes = sorted((len(g) for g in groups), reverse=True)
    assert sizes[:-1] == [3] * (len(sizes) - 1) and sizes[-1] == (len(xy) % 3 or 3)


def test_groups_join_neighbours() -> None:
    """Three tight clusters of three towers far apart are grouped as the three clusters."""
    rng = np.random.default_rng(1)
    centres = np.array([[0.0, 0.0], [5000.0, 0.0], [0.0, 5000.0]])
    xy = np.vstack([c + rng.normal(0, 50, (3, 2)) for c in centres])
    order = rng.permutation(9)
    groups = group_in_threes(xy[order])
    assert sorted(tuple(sorted(order[list(g)] // 3)) for g in groups) == [(0, 0, 0), (1, 1, 1), (2, 2, 2)]


def test_paper20_groups_and_kmeans() -> None:
    """The paper's 20 towers give 7 groups (6 of three, 1 of two) and k-means puts k sites among them."""
    problem = read_siting(PAPER20)
    groups = group_in_threes(problem.xy)
    assert sorted(len(g) for g in groups) == [2, 3, 3, 3, 3, 3, 3]
    centres = group_centres(problem.xy, groups)
    sites = kmeans_sites(centres, np.array([len(g) for g in groups]), 3, seed=0)
    assert sites.shape == (3, 2)
    lo, hi = problem.xy.min(axis=0), problem.xy.max(axis=0)
    assert np.all(sites >= lo - 1) and np.all(sites <= hi + 1)


def test_k_larger_than_groups_is_refused() -> None:
    """Asking k-means for more hangars than there are group centres names both numbers."""
    with pytest.raises(
        SitingError, match=r"k=8 is larger than the number of distinct tower-group centres \(7\)"
    ):
        kmeans_sites(np.arange(14.0).reshape(7, 2), np.ones(7), 8)


def test_reach_matches_the_planner_rule() -> None:
    """A tower is reachable from a site exactly when out-and-back plus inspection fits the usable battery."""
    data = {
        "towers": [{"id": "a", "x": 0.0, "y": 0.0, "risk": 0.5, "inspect_s": 360}],
        "uav": {"cruise_speed_mps": 20.0, "endurance_s": 2280, "reserve_fraction": 0.2},
    }
    problem = parse_siting(data)
    limit = (2280 * 0.8 - 360) * 20 / 2  # 14 640 m
    sites = np.array([[limit - 1.0, 0.0], [limit + 1.0, 0.0]])
    assert problem.reachable(sites).tolist() == [[True, False]]


def test_siting_input_errors_name_the_item() -> None:
    """A tower without coordinates or with a duplicate id is named in the error."""
    from planner.schema import InstanceError

    data = {
        "towers": [
            {"id": "a", "x": 0.0, "risk": 0.5},
            {"id": "b", "x": 1.0, "y": 1.0, "risk": 0.5},
            {"id": "b", "x": 2.0, "y": 1.0, "risk": 0.5},
        ],
        "uav": {"cruise_speed_mps": 20.0, "endurance_s": 2280, "reserve_fraction": 0.2},
    }
    with pytest.raises(InstanceError) as err:
        parse_siting(data)
    assert "tower 'a': missing y" in str(err.value) and "tower 'b': duplicate id" in str(err.value)
