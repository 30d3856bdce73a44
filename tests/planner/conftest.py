"""Small named instances shared by the planner tests."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest

from planner import Instance, read_instance

ROOT = Path(__file__).resolve().parents[2]
PAPER20 = ROOT / "planner" / "instances" / "paper20.json"
PAPER_TABLES = ROOT.parent / "shared" / "data" / "paper_tables.json"


@pytest.fixture(scope="session")
def paper20() -> Instance:
    return read_instance(PAPER20)


@pytest.fixture()
def paper20_dict() -> dict[str, Any]:
    return copy.deepcopy(json.loads(PAPER20.read_text()))


@pytest.fixture(scope="session")
def paper_tables() -> dict[str, Any]:
    return json.loads(PAPER_TABLES.read_text())


def tiny_dict() -> dict[str, Any]:
    """Three towers in a row between two hangars, a battery for two towers per sortie."""
    return {
        "name": "tiny",
        "crs": "local",
        "towers": [
            {"id": "a", "x": 100.0, "y": 0.0, "risk": 0.9, "inspect_s": 60},
            {"id": "b", "x": 200.0, "y": 0.0, "risk": 0.5, "inspect_s": 60},
            {"id": "c", "x": 300.0, "y": 0.0, "risk": 0.7, "inspect_s": 60},
        ],
        "hangars": [{"id": "H1", "x": 0.0, "y": 0.0}, {"id": "H2", "x": 400.0, "y": 0.0}],
        "uav": {"cruise_speed_mps": 10.0, "endurance_s": 250.0, "reserve_fraction": 0.2},
        "start_hangar": "H1",
    }


@pytest.fixture()
def tiny() -> dict[str, Any]:
    return tiny_dict()
