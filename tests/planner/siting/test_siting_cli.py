"""`towerpatrol site-hangars` end to end in a subprocess: the paper's instance, JSON output, bad input."""

from __future__ import annotations

import json
from pathlib import Path

from planner import read_instance
from tests.cli import towerpatrol

ROOT = Path(__file__).parents[3]
PAPER20 = ROOT / "planner" / "instances" / "paper20.json"


def test_paper20_k3_writes_a_plannable_instance(tmp_path: Path) -> None:
    """--k 3 on paper20 prints the table and writes 3 hangars from which the planner finds a feasible plan."""
    out = tmp_path / "sited.json"
    done = towerpatrol("site-hangars", PAPER20, "--k", "3", "-o", out, "--time-limit", "1")
    assert done.returncode == 0, done.stderr
    assert "k-means" in done.stdout and f"-> {out}" in done.stdout
    inst = read_instance(out)
    assert inst.num_hangars == 3 and inst.num_towers == 20
    plan = towerpatrol("plan", out, "--time-limit", "1", "--json")
    assert plan.returncode == 0, plan.stderr
    assert json.loads(plan.stdout)["feasible"] is True


def test_json_output_is_json(tmp_path: Path) -> None:
    """--json prints only JSON (the MILP library's banner does not reach stdout), one layout per k."""
    done = towerpatrol("site-hangars", PAPER20, "--k", "2,3", "--json", "--time-limit", "0.5", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert [row["k"] for row in data["layouts"]] == [2, 3]
    assert data["chosen"]["k"] == 2 and (tmp_path / "paper20-hangars.json").exists()


def test_k_above_the_groups_is_a_clear_error(tmp_path: Path) -> None:
    """k = 8 on 20 towers (7 groups) exits 2 naming the limit, and writes nothing."""
    done = towerpatrol("site-hangars", PAPER20, "--k", "8", cwd=tmp_path)
    assert done.returncode == 2
    assert "k=8 is larger than the number of tower groups (7" in done.stderr
    assert not list(tmp_path.iterdir())


def test_bad_k_and_line_without_risk(tmp_path: Path) -> None:
    """A malformed --k, and a line CSV without risk and no --risk, are refused with what is wrong."""
    assert "expected N, A..B" in towerpatrol("site-hangars", PAPER20, "--k", "two").stderr
    line = tmp_path / "line.csv"
    line.write_text("seq,lat,lon\n0,-16.5,-67.9\n1,-16.501,-67.9\n")
    done = towerpatrol("site-hangars", line, "--k", "1")
    assert done.returncode == 2 and "no risk value" in done.stderr
