"""The CLI commands of the MAVLink side, run as real processes."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

from typer.testing import CliRunner

from app.cli import cli
from tests.mission.conftest import PAPER20, PAPER_ROUTE, ROOT

ROUTE = ",".join(PAPER_ROUTE)
ORIGIN = "38.13938,-3.17298"
runner = CliRunner()


def towerpatrol(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "app.cli", *args], capture_output=True, text=True, env=env, timeout=timeout
    )


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def run(*args: str) -> tuple[int, str]:
    """Run a command in-process: its exit code and everything it printed."""
    out = runner.invoke(cli, list(args))
    return out.exit_code, out.output


def test_export_mission_writes_one_plan_per_sortie(tmp_path: Path) -> None:
    """export-mission --format plan writes five .plan files for the paper's route, each valid JSON."""
    code, output = run("export-mission", str(PAPER20), ROUTE, "--origin", ORIGIN, "--out", str(tmp_path))
    assert code == 0, output
    files = sorted(tmp_path.glob("*.plan"))
    assert len(files) == 5 and output.split() == [str(f) for f in files]
    assert json.loads(files[0].read_text())["fileType"] == "Plan"
    code, _ = run("export-mission", str(PAPER20), ROUTE, "--origin", ORIGIN, "--out", str(tmp_path),
                  "--format", "geojson")  # fmt: skip
    assert code == 0 and json.loads((tmp_path / "paper20.geojson").read_text())["features"]


def test_export_mission_errors_name_the_problem(tmp_path: Path) -> None:
    """A local instance without --origin, an unknown format and an infeasible route each exit 2 clearly."""
    code, output = run("export-mission", str(PAPER20), ROUTE, "--out", str(tmp_path))
    assert code == 2 and "give --origin LAT,LON" in output
    code, output = run("export-mission", str(PAPER20), ROUTE, "--origin", ORIGIN, "--format", "kml")
    assert code == 2 and "--format must be one of plan, wpl, geojson" in output
    code, output = run("export-mission", str(PAPER20), "I,1,I", "--origin", ORIGIN)
    assert code == 2 and "not feasible" in output
    code, output = run("export-mission", str(PAPER20), ROUTE, "--origin", "38.1")
    assert code == 2 and "--origin must be 2 comma-separated numbers" in output


def test_mock_autopilot_flags_are_validated() -> None:
    """Bad --home, --vehicle and fault values exit 2 with a message naming them."""
    code, output = run("mock-autopilot", "--listen", "udpin://127.0.0.1:0", "--home", "38,-3")
    assert code == 2 and "--home must be 3 comma-separated numbers" in output
    code, output = run(
        "mock-autopilot", "--listen", "udpin://127.0.0.1:0", "--home", "38,-3,0", "--loss-in", "2"
    )
    assert code == 2 and "loss_in" in output
    code, output = run("mock-autopilot", "--listen", "tcp://x:1", "--home", "38,-3,0")
    assert code == 2 and "udpin:// or udpout://" in output
    code, output = run("mock-autopilot", "--vehicle", "udpin://127.0.0.1:0,38,-3")
    assert code == 2 and "LAT,LON,ALT must be 3 comma-separated numbers" in output
    code, output = run("mock-autopilot", "--vehicle", "udpin://127.0.0.1:0,38,-3,0", "--home", "38,-3,0")
    assert code == 2 and "not both" in output
    code, output = run(
        "mock-autopilot", "--vehicle", "udpin://127.0.0.1:0,38,-3,0", "--vehicle", "tcp://x:1,1,2,3"
    )
    assert code == 2 and "udpin:// or udpout://" in output


def test_fly_a_small_line_on_the_mock_autopilot_process(tmp_path: Path) -> None:
    """`fly` dispatches a two-sortie line to a `mock-autopilot` process and ends done, state on disk."""
    instance = {
        "name": "two", "crs": "wgs84",
        "towers": [{"id": "a", "lat": 38.1400, "lon": -3.1700, "risk": 0.5, "inspect_s": 60},
                   {"id": "b", "lat": 38.1410, "lon": -3.1690, "risk": 0.6, "inspect_s": 60}],
        "hangars": [{"id": "H", "lat": 38.1394, "lon": -3.1730, "max_departures": 4}],
        "uav": {"cruise_speed_mps": 20.0, "endurance_s": 600, "reserve_fraction": 0.2},
        "start_hangar": "H",
    }  # fmt: skip
    path = tmp_path / "two.json"
    path.write_text(json.dumps(instance))
    port = free_udp_port()
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    mock = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "mock-autopilot", "--listen", f"udpin://127.0.0.1:{port}",
         "--home", "38.1394,-3.1730,0", "--speedup", "200", "--swap-s", "10"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        state = tmp_path / "state.json"
        args = ["--state", str(state), "--swap-s", "0.2", "--flight-timeout-s", "60"]
        r = towerpatrol("fly", str(path), "H,a,H,b,H", "--vehicle", f"udpout://127.0.0.1:{port}", *args)
    finally:
        mock.terminate()
        mock.wait(timeout=10)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "dispatch done" in r.stdout
    saved = json.loads(state.read_text())
    assert saved["state"]["steps"] == ["done", "done"]
    assert [e["tower"] for e in (ev["detail"] for ev in saved["events"]) if "tower" in e] == ["a", "b"]
