"""The split chooses the best battery swaps for a fixed order, exactly."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import Instance, Weights, parse_instance
from planner.evaluate import evaluate_nodes
from planner.kernel import KernelData
from planner.split import ratio_sum, split, to_route
from tests.planner.conftest import tiny_dict
from tests.planner.strategies import brute_force_split, instances, weights


def split_objective(inst: Instance, order: np.ndarray, w: Weights) -> tuple[float, float]:
    """The split's own cost plus the ratio term, and the evaluator's objective of its route."""
    data = KernelData.of(inst, w)
    result = split(data, order)
    if not result.feasible:
        return float("inf"), float("inf")
    ev = evaluate_nodes(inst, to_route(data, order, result), w)
    assert ev.feasible, ev.violations
    return result.cost + data.coef_ratio * ratio_sum(order, data.risk), ev.objective


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=instances(max_towers=5), w=weights(), data=st.data())
def test_split_equals_brute_force(inst: Instance, w: Weights, data: st.DataObject) -> None:
    """On short orders the split's objective equals the best over all cut and hangar choices."""
    order = np.array(data.draw(st.permutations(range(inst.num_towers))), dtype=np.int64)
    own, judged = split_objective(inst, order, w)
    expect = brute_force_split(inst, [inst.tower_ids[t] for t in order], w)
    if np.isinf(expect):
        assert np.isinf(own)
    else:
        assert own == pytest.approx(judged, rel=1e-9)
        assert judged == pytest.approx(expect, rel=1e-9)


def test_split_respects_departure_limits() -> None:
    """With hangar H1 allowed one departure, the split flies H1 -> H2 and continues from H2."""
    data = tiny_dict()
    data["hangars"][0]["max_departures"] = 1
    inst = parse_instance(data)
    w = Weights()
    d = KernelData.of(inst, w)
    result = split(d, np.array([0, 1, 2]))
    route = [inst.node_id(v) for v in to_route(d, np.array([0, 1, 2]), result)]
    assert (
        route.count("H1") == 1 and evaluate_nodes(inst, to_route(d, np.array([0, 1, 2]), result), w).feasible
    )


def test_split_reports_an_order_it_cannot_fly() -> None:
    """When no hangar chain can serve the order, the split says infeasible instead of guessing."""
    data = tiny_dict()
    data["uav"]["max_towers_per_sortie"] = 1
    data["hangars"][0]["max_departures"] = 1
    data["hangars"][1]["max_departures"] = 1
    inst = parse_instance(data)
    assert not split(KernelData.of(inst, Weights()), np.array([0, 1, 2])).feasible
