"""The long commands show progress on stderr (never on stdout, nothing with --json), and every error is one
message with the exit status the README promises, never a traceback: as a user runs them, in a subprocess."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path
from typing import Any

from tests.cli import towerpatrol

ROOT = Path(__file__).resolve().parents[2]
PAPER20 = ROOT / "planner" / "instances" / "paper20.json"


def paper20(tmp_path: Path, change: Any = None) -> Path:
    """paper20.json as a file in `tmp_path`, after `change(data)`."""
    data = json.loads(PAPER20.read_text())
    if change is not None:
        change(data)
    path = tmp_path / "instance.json"
    path.write_text(json.dumps(data))
    return path


def no_traceback(done: subprocess.CompletedProcess[str]) -> None:
    assert "Traceback" not in done.stdout + done.stderr
    assert 'File "' not in done.stderr


def test_plan_shows_a_moving_bar_on_stderr_and_none_with_json(tmp_path: Path) -> None:
    """On a terminal the bar is redrawn as the search goes (several percentages), on stderr only; a pipe
    gets the finished bar once; --json prints JSON alone."""
    moving = towerpatrol("plan", PAPER20, "--time-limit", "2", tty=True)
    assert moving.returncode == 0, moving.stderr
    shown = {int(p) for p in re.findall(r"(\d+)%", moving.stderr)}
    assert len(shown) >= 3 and 100 in shown, moving.stderr
    assert "planning 20 towers" in moving.stderr and "━" not in moving.stdout
    assert "feasible" in moving.stdout
    piped = towerpatrol("plan", PAPER20, "--iterations", "20")
    assert piped.returncode == 0 and "planning 20 towers" in piped.stderr and "100%" in piped.stderr
    quiet = towerpatrol("plan", PAPER20, "--iterations", "20", "--json")
    assert quiet.returncode == 0 and quiet.stderr == ""
    assert json.loads(quiet.stdout)["feasible"] is True


def test_compare_and_site_hangars_show_progress_and_no_solver_banner(tmp_path: Path) -> None:
    """compare and site-hangars draw their bar on stderr; HiGHS's banner is nowhere, with or without
    --json (site-hangars' --json is quiet)."""
    compared = towerpatrol("compare", PAPER20, "--solvers", "hgs,ga", "--time-limit", "0.2")
    assert compared.returncode == 0, compared.stderr
    assert "comparing 2 solvers" in compared.stderr and "100%" in compared.stderr
    sited = towerpatrol("site-hangars", PAPER20, "--k", "2,3", "--time-limit", "0.3", cwd=tmp_path)
    assert sited.returncode == 0, sited.stderr
    assert "siting 20 towers" in sited.stderr and "100%" in sited.stderr
    quiet = towerpatrol("site-hangars", PAPER20, "--k", "2", "--time-limit", "0.3", "--json", cwd=tmp_path)
    assert quiet.returncode == 0 and quiet.stderr == ""
    json.loads(quiet.stdout)
    for done in (compared, sited, quiet):
        assert "HiGHS" not in done.stdout + done.stderr


def _one_departure_each(data: dict[str, Any]) -> None:
    for hangar in data["hangars"]:
        hangar["max_departures"] = 1


def _far_tower(data: dict[str, Any]) -> None:
    far = dict(data["towers"][0], id="far")
    far["x"] += 70_000.0
    data["towers"].append(far)


def test_infeasible_instances_exit_1_with_the_reason(tmp_path: Path) -> None:
    """Every hangar allowed one departure, or a tower 70 km from every hangar: exit 1 (a negative verdict),
    the reason in words, no traceback; the same with --json, whose result says why."""
    for change, reason in (
        (_one_departure_each, "at most 12 of 20 towers can be served"),
        (_far_tower, "tower 'far': no hangar can serve it within one battery"),
    ):
        path = paper20(tmp_path, change)
        done = towerpatrol("plan", path, "--time-limit", "2")
        assert done.returncode == 1, done.stdout + done.stderr
        assert "INFEASIBLE (proven)" in done.stdout and reason in done.stdout
        no_traceback(done)
        as_json = towerpatrol("plan", path, "--time-limit", "2", "--json")
        assert as_json.returncode == 1 and reason in json.loads(as_json.stdout)["violations"][0]


def _many_problems(data: dict[str, Any]) -> None:
    data["towers"][0]["risk"] = 1.7
    data["towers"][2]["id"] = data["towers"][1]["id"]
    data["start_hangar"] = "H9"


def test_an_invalid_instance_exits_2_listing_every_problem_in_one_message(tmp_path: Path) -> None:
    """A risk of 1.7 does not hide a duplicate id or an unknown start hangar: one error on stderr, headed
    by the file, each problem on its own line, exit 2, for plan, evaluate and site-hangars alike."""
    path = paper20(tmp_path, _many_problems)
    dup = json.loads(PAPER20.read_text())["towers"][1]["id"]
    for args in (("plan", path), ("evaluate", path, "I → 1 → I"), ("site-hangars", path, "--k", "2")):
        done = towerpatrol(*args, cwd=tmp_path)
        assert done.returncode == 2, done.stdout + done.stderr
        assert done.stdout == ""
        no_traceback(done)
        lines = done.stderr.strip().splitlines()
        assert lines[0].startswith("error: ") and str(path) in lines[0]
        assert sum(line.startswith("error") for line in lines) == 1
        text = done.stderr
        assert "risk: Input should be less than or equal to 1" in text
        assert f"tower '{dup}': duplicate id" in text
        if args[0] != "site-hangars":  # siting replaces the hangars, and so the start hangar
            assert "start_hangar 'H9' is not a hangar of this instance" in text
