"""`towerpatrol plan` and `towerpatrol evaluate` as a user runs them, and the exit status of a crash."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import pytest
from typer.testing import CliRunner

from app.cli import cli, main
from planner.generate import corridor, hangars_along, line_instance, synthetic_risk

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


def test_evaluate_reads_what_plan_json_prints(tmp_path: Path) -> None:
    """`plan --json` saved to a file, or passed as the text itself, evaluates to the plan's distance and
    exits 0; a JSON object without a route is bad input naming "route"."""
    planned = runner.invoke(cli, ["plan", PAPER20, "--iterations", "3", "--json"])
    assert planned.exit_code == 0, planned.output
    plan = json.loads(planned.stdout)
    plan_file = tmp_path / "plan.json"
    plan_file.write_text(planned.stdout)
    for route in (str(plan_file), planned.stdout):
        out = runner.invoke(cli, ["evaluate", PAPER20, route, "--json"])
        assert out.exit_code == 0, out.output
        assert json.loads(out.stdout)["distance_m"] == pytest.approx(plan["distance_m"])
    no_route = tmp_path / "no-route.json"
    no_route.write_text(json.dumps({"distance_m": 1.0}))
    out = runner.invoke(cli, ["evaluate", PAPER20, str(no_route)])
    assert out.exit_code == 2 and '"route"' in out.output and "it has none" in out.output


def _crash(*_args: Any) -> NoReturn:
    raise RuntimeError("disk on fire\nand smoking")


def test_a_crash_exits_3_with_one_line_and_the_traceback_only_with_debug(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """An exception no command handles exits 3 with one line on stderr; `--debug` prints the traceback
    instead; a usage error still exits 2."""
    monkeypatch.setattr("app.cli.plan.read_route", _crash)
    for argv, debug in ((["evaluate", PAPER20, "I"], False), (["--debug", "evaluate", PAPER20, "I"], True)):
        monkeypatch.setattr(sys, "argv", ["towerpatrol", *argv])
        with pytest.raises(SystemExit) as exited:
            main()
        err = capsys.readouterr().err
        assert exited.value.code == 3
        if debug:
            assert "Traceback (most recent call last)" in err and "_crash" in err
            assert err.rstrip().endswith("RuntimeError: disk on fire\nand smoking")
        else:
            assert err.splitlines() == [
                "towerpatrol: internal error: RuntimeError: disk on fire and smoking "
                "(run with --debug for the traceback)"
            ]
    monkeypatch.setattr(sys, "argv", ["towerpatrol", "evaluate", "--no-such-option"])
    with pytest.raises(SystemExit) as exited:
        main()
    assert exited.value.code == 2 and "No such option" in capsys.readouterr().err


def test_a_line_with_too_few_departures_is_proven_infeasible_exit_1(tmp_path: Path) -> None:
    """Hangars every 20 towers with 4 departures each on a 490-tower corridor: no search, the counting
    reason in words, exit 1 (a verdict, not bad input), and the JSON says it is proven."""
    rng = np.random.default_rng(3)
    xy = corridor(490, rng)
    data = line_instance("sparse hangars", xy, hangars_along(xy, 20), synthetic_risk(490, rng))
    for hangar in data["hangars"]:
        hangar["max_departures"] = 4
    path = tmp_path / "sparse.json"
    path.write_text(json.dumps(data))
    out = runner.invoke(cli, ["plan", str(path), "--time-limit", "5"])
    assert out.exit_code == 1, out.output
    assert "INFEASIBLE (proven)" in out.output
    assert f"of 490 towers can be served: {len(data['hangars'])} hangars reachable from 'H0'" in out.output
    out = runner.invoke(cli, ["plan", str(path), "--time-limit", "5", "--json"])
    result = json.loads(out.output)
    assert out.exit_code == 1 and result["proven_infeasible"] and result["route"] == []
    assert result["iterations"] == 0 and "one sortie inspects at most 4 towers" in result["violations"][0]
