"""`towerpatrol ARGS` in a fresh interpreter, as a user runs it, for the CLI tests of every package."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def towerpatrol(
    *args: str | Path, tty: bool = False, cwd: Path | None = None
) -> subprocess.CompletedProcess[str]:
    """The command's exit status and output; `tty` makes rich draw as on a terminal (FORCE_COLOR)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "120"}
    env.pop("FORCE_COLOR", None)
    if tty:
        env["FORCE_COLOR"] = "1"
    return subprocess.run(
        [sys.executable, "-m", "app.cli", *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        cwd=cwd,
    )
