"""`towerpatrol plan` and `towerpatrol evaluate` as a user runs them."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from typer.testing import CliRunner

from app.cli import cli

ROOT = Path(__file__).resolve().parents[2]
PAPER20 = str(ROOT / "planner" / "instances" / "paper20.json")
runner = CliRunner()


def test_plan_json_is_a_feasible_plan_result() -> None:
    """`plan --json` prints the plan-result contract of DESIGN.md with a feasible route."""
    out = runner.invoke(cli, ["plan", PAPER20, "--alpha", "1", "--beta", "0", "--iterations", "40", "--json"])
    assert out.exit_code == 0, out.output
    plan = json.loads(out.output)
    for key in ("route", "sorties", "distance_m", "risk_ratio_sum", "risk_latency", "objective", "feasible",
                "violations", "solver", "seed", "runtime_s"):  # fmt: skip
        assert key in plan
    assert plan["feasible"] and plan["route"][0] == "I" and plan["violations"] == []
    assert {"from", "to", "towers", "distance_m", "energy_s", "reserve_left_s"} <= set(plan["sorties"][0])


def test_evaluate_accepts_the_paper_notation() -> None:
    """The paper's printed alpha=1 route scores 5940.4 m and exits 0 as feasible."""
    route = (
        "I → 7 → 16 → 2 → 4 → I → 5 → 3 → 12 → 17 → III → 6 → 10 → 13 → 8 → III → 11 → 18 → 19 → 14 → II "
        "→ 15 → 1 → 20 → 9 → I"
    )
    out = runner.invoke(cli, ["evaluate", PAPER20, route])
    assert out.exit_code == 0, out.output
    assert "distance 5940.4 m" in out.output and "feasible" in out.output


def test_evaluate_infeasible_route_exits_1_with_violations(tmp_path: Path) -> None:
    """A route read from a JSON file that skips towers exits 1 and lists what is wrong."""
    route_file = tmp_path / "route.json"
    route_file.write_text(json.dumps(["I", "4", "12", "I"]))
    out = runner.invoke(cli, ["evaluate", PAPER20, str(route_file), "--json"])
    assert out.exit_code == 1
    result = json.loads(out.output)
    assert not result["feasible"] and "tower '1' is never inspected" in result["violations"]


def test_bad_input_gives_a_clear_error(tmp_path: Path) -> None:
    """An invalid instance, unknown route ids and bad weights exit 2 with a message naming the problem."""
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"towers": [], "hangars": [], "uav": {}, "start_hangar": "I"}))
    out = runner.invoke(cli, ["plan", str(bad)])
    assert out.exit_code == 2 and "invalid instance" in out.output and "towers" in out.output
    out = runner.invoke(cli, ["evaluate", PAPER20, "I → 99 → I"])
    assert out.exit_code == 2 and "'99' (position 1)" in out.output
    out = runner.invoke(cli, ["plan", PAPER20, "--alpha", "0", "--beta", "0"])
    assert out.exit_code == 2 and "must not both be 0" in out.output


def test_console_entry_point_runs() -> None:
    """`python -m app.cli --help` lists the commands (the `towerpatrol` script calls the same main)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        [sys.executable, "-m", "app.cli", "--help"], capture_output=True, text=True, env=env, check=True
    )
    assert "plan" in out.stdout and "evaluate" in out.stdout
