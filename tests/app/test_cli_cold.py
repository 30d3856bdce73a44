"""A fresh clone's first plan: with numba's cache empty, the kernels compile before the clock starts, so
`towerpatrol plan --time-limit 1` still searches for its whole second and finds paper20's optimum."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TOWERPATROL = Path(sys.executable).with_name("towerpatrol")


@pytest.mark.slow
def test_cold_cache_plan_reaches_the_paper20_optimum(tmp_path: Path) -> None:
    """Empty NUMBA_CACHE_DIR: the plan is the proven optimum 5009.16 m, and the search had iterations."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    paper20 = ROOT / "planner" / "instances" / "paper20.json"
    cmd = [str(TOWERPATROL), "plan", str(paper20), "--time-limit", "1", "--json"]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["feasible"] and result["iterations"] > 0
    assert result["distance_m"] == pytest.approx(5009.16, abs=0.05)
    assert any((tmp_path / "numba").rglob("*.nbi"))  # the compile went to the empty cache, not an old one
