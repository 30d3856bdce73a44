"""`towerpatrol risk synth|train|score|report` end to end in a subprocess, and its error exits."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from tests.cli import towerpatrol


def test_train_score_report(tmp_path: Path) -> None:
    """synth writes a table, train saves a versioned model, score prints P_H per tower, report metrics."""
    table, model = tmp_path / "table.csv", tmp_path / "model.json"
    assert towerpatrol("risk", "synth", "-o", table).returncode == 0
    trained = towerpatrol("risk", "train", table, "-o", model, "--thresholds", "slope_deg=8,12,20")
    assert trained.returncode == 0, trained.stderr
    saved = json.loads(model.read_text())
    assert saved["version"].startswith("nb-") and saved["factors"][1]["thresholds"] == [8, 12, 20]
    assert "ROC AUC" in trained.stdout
    towers = tmp_path / "towers.csv"
    lines = table.read_text().splitlines()[:4]
    towers.write_text("\n".join(",".join(line.split(",")[:-1]) for line in lines) + "\n")
    scored = towerpatrol("risk", "score", model, towers)
    assert scored.returncode == 0, scored.stderr
    rows = list(csv.DictReader(scored.stdout.splitlines()))
    assert [r["tower_id"] for r in rows] == ["SYN-001", "SYN-002", "SYN-003"]
    assert all(0 < float(r["p_high"]) < 1 for r in rows)
    report = towerpatrol("risk", "report", model, table, "--json")
    assert report.returncode == 0, report.stderr
    assert json.loads(report.stdout)["on_table"]["records"] == 372


def test_one_class_table_fails_clearly(tmp_path: Path) -> None:
    """A table with only abnormal records exits 2 with a message saying both states are needed."""
    table = tmp_path / "t.csv"
    assert towerpatrol("risk", "synth", "-o", table, "--records", "10", "--abnormal", "10").returncode == 0
    out = towerpatrol("risk", "train", table, "-o", tmp_path / "m.json")
    assert out.returncode == 2
    assert "only 'abnormal' records" in out.stderr
    assert not (tmp_path / "m.json").exists()
