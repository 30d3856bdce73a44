"""`towerpatrol compare` as a user runs it: the Table 6 comparison, several runs, the convergence plot."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from app.cli import cli
from planner.baselines.compare import DEFAULT_SOLVERS

ROOT = Path(__file__).resolve().parents[2]
PAPER20 = str(ROOT / "planner" / "instances" / "paper20.json")
runner = CliRunner()


def rows_of(output: str) -> dict[str, list[str]]:
    """Table rows by algorithm name (the first column), split on runs of two or more spaces."""
    rows = {}
    for line in output.splitlines():
        cells = [c for c in line.split("  ") if c.strip()]
        if cells and cells[0].strip() in DEFAULT_SOLVERS:
            rows[cells[0].strip()] = [c.strip() for c in cells]
    return rows


def test_compare_prints_every_algorithm_on_paper20() -> None:
    """By default the table has our solver and all four paper algorithms with both decoders, each row
    with a route in the paper's notation, distance, risk sum, objective and feasibility."""
    out = runner.invoke(cli, ["compare", PAPER20, "--time-limit", "0.05"])
    assert out.exit_code == 0, out.output
    header = next(line for line in out.output.splitlines() if line.startswith("algorithm"))
    for column in ("route", "distance m", "risk sum", "objective", "feasible", "time s"):
        assert column in header
    rows = rows_of(out.output)
    assert set(rows) == set(DEFAULT_SOLVERS)
    for name, cells in rows.items():
        route, distance, risk, objective, feasible = cells[1:6]
        assert route.startswith("I → ") and route.endswith("→ …"), name
        assert float(distance) > 0 and float(risk) > 0 and float(objective) > 0
        assert feasible == "yes", name


def test_runs_give_best_mean_worst_and_full_routes() -> None:
    """With --runs K each row gives best <= mean <= worst objective and K/K feasible runs; --full-route
    prints the whole route, ending at a hangar."""
    args = ["--time-limit", "0.05", "--runs", "2", "--solvers", "hgs,pso", "--full-route"]
    out = runner.invoke(cli, ["compare", PAPER20, *args])
    assert out.exit_code == 0, out.output
    assert "best f" in out.output and "worst f" in out.output
    rows = rows_of(out.output)
    assert set(rows) == {"hgs", "pso"}
    for cells in rows.values():
        route = cells[1].split(" → ")
        best, mean, worst = (float(c) for c in cells[4:7])
        assert best <= mean <= worst and cells[7] == "2/2"
        hangars = ("I", "II", "III")
        assert len([v for v in route if v not in hangars]) == 20 and route[-1] in hangars


def test_plot_writes_a_png(tmp_path: Path) -> None:
    """--plot FILE.png writes the convergence curves as a PNG image."""
    target = tmp_path / "curves.png"
    out = runner.invoke(
        cli, ["compare", PAPER20, "--time-limit", "0.05", "--solvers", "hgs,aco", "--plot", str(target)]
    )
    assert out.exit_code == 0, out.output
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"convergence plot: {target}" in out.output


def test_plot_without_matplotlib_is_a_clear_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Without matplotlib, --plot fails before any search with a message saying what to install."""
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    out = runner.invoke(cli, ["compare", PAPER20, "--plot", str(tmp_path / "c.png")])
    assert out.exit_code == 2
    assert "--plot needs matplotlib" in out.output and "algorithm" not in out.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--solvers", "hgs,lkh"], "unknown solver 'lkh'"),
        (["--runs", "0"], "--runs must be >= 1"),
        (["--time-limit", "0"], "time_limit_s must be > 0"),
        (["--plot", "curves.pdf"], "must end in .png"),
        (["--alpha", "-1"], "alpha and beta must be >= 0"),
    ],
)
def test_bad_options_are_named(args: list[str], message: str) -> None:
    """Each bad option exits with status 2 and a message naming what is wrong."""
    out = runner.invoke(cli, ["compare", PAPER20, *args])
    assert out.exit_code == 2 and message in out.output


def test_console_entry_point_runs_compare() -> None:
    """`python -m app.cli compare` works as a separate process."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "app.cli", "compare", PAPER20, "--time-limit", "0.05", "--solvers", "hgs,ga"]
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    assert set(rows_of(done.stdout)) == {"hgs", "ga"}
