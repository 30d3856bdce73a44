"""The evaluator scores any route, the paper's printed ones included, and names every broken rule."""

from __future__ import annotations

import pytest

from planner import RouteError, Scale, Weights, evaluate, parse_instance, parse_route
from tests.planner.conftest import tiny_dict


def test_paper_notation_is_parsed() -> None:
    """The paper's 'I → 4 → 12' form, ASCII arrows and comma lists give the same ids."""
    assert parse_route("I → 4 → 12 → II") == ["I", "4", "12", "II"]
    assert parse_route("I -> 4 -> 12 -> II") == parse_route("I,4,12,II") == ["I", "4", "12", "II"]
    assert parse_route('["I", "4"]') == ["I", "4"]


def test_paper_alpha1_route_is_5940_m_and_feasible(paper20, paper_tables) -> None:  # type: ignore[no-untyped-def]
    """The paper's alpha=1 route of Table 5 is 5940.4 m, five sorties of four towers, feasible."""
    row = next(r for r in paper_tables["table5_routes"] if r["alpha"] == 1)
    ev = evaluate(paper20, row["route"])
    assert ev.distance_m == pytest.approx(5940.4, abs=0.05)
    assert ev.feasible and [len(s.towers) for s in ev.sorties] == [4] * 5
    assert all(s.reserve_left_s >= 0.2 * 2280 for s in ev.sorties)


def test_every_paper_route_is_scored(paper20, paper_tables) -> None:  # type: ignore[no-untyped-def]
    """All Table 5 and Table 6 routes evaluate; only the alpha=0 row is infeasible, for the right reason."""
    rows = paper_tables["table5_routes"] + paper_tables["table6_routes"]
    shortest = min(evaluate(paper20, r["route"]).distance_m for r in rows if r.get("alpha") != 0)
    assert shortest == pytest.approx(5180.7, abs=0.05)
    for row in rows:
        ev = evaluate(paper20, row["route"], Weights(row.get("alpha", 0.5), row.get("beta", 0.5)))
        if row.get("alpha") == 0:
            assert not ev.feasible
            assert set(ev.violations) == {"tower '1' is inspected 2 times", "tower '11' is never inspected"}
        else:
            assert ev.feasible, ev.violations


def test_objective_uses_the_documented_normalisation(paper20, paper_tables) -> None:  # type: ignore[no-untyped-def]
    """f = alpha * distance / D_ref + beta * ratio_sum / (n - 1), with D_ref the MST lower bound."""
    row = paper_tables["table5_routes"][5]
    ev = evaluate(paper20, row["route"], Weights(0.5, 0.5))
    scale = Scale.of(paper20)
    expect = 0.5 * ev.distance_m / scale.distance_ref_m + 0.5 * ev.risk_ratio_sum / 19
    assert ev.objective == pytest.approx(expect)
    assert scale.distance_ref_m < 5009.2


def test_ratio_term_skips_hangar_stops() -> None:
    """Consecutive towers across a hangar stop still form a ratio pair."""
    inst = parse_instance(tiny_dict())
    ev = evaluate(inst, ["H1", "a", "H1", "b", "c", "H2"])
    assert ev.risk_ratio_sum == pytest.approx(0.5 / 0.9 + 0.7 / 0.5)


def test_latency_counts_arrival_times() -> None:
    """Arrival times add flight at cruise speed and the inspections before, across sorties."""
    inst = parse_instance(tiny_dict())
    ev = evaluate(inst, ["H1", "a", "b", "H1", "c", "H2"])
    # a at 10 s; b at 10 + 60 + 10 = 80 s; sortie 1 lands at 80 + 60 + 20 = 160 s; c at 160 + 30 = 190 s
    assert ev.risk_latency == pytest.approx(0.9 * 10 + 0.5 * 80 + 0.7 * 190)
    assert [s.energy_s for s in ev.sorties] == pytest.approx([160.0, 100.0])


def test_energy_violation_names_the_sortie() -> None:
    """Three towers in one sortie break the reserve; the message names the sortie and the figures."""
    inst = parse_instance(tiny_dict())
    ev = evaluate(inst, ["H1", "a", "b", "c", "H2"])
    assert ev.violations == ("sortie 1 (H1 → H2): needs 220.0 s, leaving 30.0 s; the reserve is 50.0 s",)


def test_departure_limit_and_tower_cap_are_checked() -> None:
    """Leaving a hangar too often and too many towers per sortie are named."""
    data = tiny_dict()
    data["hangars"][0]["max_departures"] = 1
    data["uav"]["max_towers_per_sortie"] = 1
    inst = parse_instance(data)
    ev = evaluate(inst, ["H1", "a", "H1", "b", "H1", "c", "H2"])
    assert "hangar 'H1' is left 3 times, at most 1" in ev.violations
    ev = evaluate(inst, ["H1", "a", "b", "H1", "c", "H2"])
    assert "sortie 1 (H1 → H1): 2 towers, at most 1" in ev.violations


def test_start_and_end_rules() -> None:
    """A route must start at the start hangar and end at a hangar."""
    inst = parse_instance(tiny_dict())
    ev = evaluate(inst, ["H2", "a", "b", "H1", "c"])
    assert any("not at the start hangar 'H1'" in v for v in ev.violations)
    assert "route ends at tower 'c', not at a hangar" in ev.violations


def test_unknown_ids_are_an_error() -> None:
    """Ids that are neither towers nor hangars raise RouteError naming them and their position."""
    inst = parse_instance(tiny_dict())
    with pytest.raises(RouteError, match=r"'zz' \(position 2\)"):
        evaluate(inst, ["H1", "a", "zz", "H2"])
    with pytest.raises(RouteError, match="empty"):
        evaluate(inst, [])


def test_weights_are_validated() -> None:
    """Negative, non-finite or all-zero weights and unknown risk terms are refused."""
    for bad in [dict(alpha=-1), dict(alpha=0, beta=0), dict(alpha=float("nan")), dict(risk_term="x")]:
        with pytest.raises(ValueError):
            Weights(**bad)  # type: ignore[arg-type]
