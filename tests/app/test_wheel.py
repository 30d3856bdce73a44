"""A plain (non-editable) install works: the wheel carries the Alembic migrations and the dashboard's
files, and `towerpatrol db upgrade` run from it, away from the source tree, makes the schema."""

from __future__ import annotations

import os
import sqlite3
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tests.app.conftest import REPO

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(REPO)],
        check=True,
        capture_output=True,
    )
    (built,) = out.glob("towerpatrol-*.whl")
    return built


def test_the_wheel_carries_the_migrations_and_the_dashboard(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    versions = {n for n in names if n.startswith("app/migrations/versions/") and n.endswith(".py")}
    assert len(versions) == len(list((REPO / "app" / "migrations" / "versions").glob("*.py")))
    assert {"app/migrations/env.py", "app/migrations/script.py.mako"} <= names
    assert {"app/dashboard/index.html", "app/dashboard/app.js", "app/dashboard/map.js"} <= names
    assert {
        "app/dashboard/vendor/swagger-ui/swagger-ui-bundle.js",
        "app/dashboard/vendor/swagger-ui/swagger-ui.css",
    } <= names


def test_db_upgrade_from_the_installed_wheel_makes_the_schema(wheel: Path, tmp_path: Path) -> None:
    """Installed into a folder of its own and run with the source tree off the path, the CLI migrates an
    empty SQLite database to the newest revision."""
    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel)],
        check=True,
        capture_output=True,
    )
    database = tmp_path / "towerpatrol.db"
    env = {k: v for k, v in os.environ.items() if not k.startswith("TOWERPATROL_")}
    env |= {"PYTHONPATH": str(site), "TOWERPATROL_DATABASE_URL": f"sqlite:///{database}"}
    code = "import app, sys; from app.cli import main; print(app.__file__, file=sys.stderr); main()"
    run = subprocess.run(
        [sys.executable, "-P", "-c", code, "db", "upgrade"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    assert run.stderr.splitlines()[0].startswith(str(site))  # the installed copy ran, not the source tree
    heads = [p.stem.split("_")[0] for p in (REPO / "app" / "migrations" / "versions").glob("*.py")]
    with sqlite3.connect(database) as conn:
        (revision,) = conn.execute("SELECT version_num FROM alembic_version").fetchone()
        tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    assert revision == max(heads) and f"database at revision {revision}" in run.stdout
    assert {"lines", "towers", "plans", "dispatches"} <= tables


def test_the_lock_file_pins_every_dependency_within_its_range() -> None:
    """constraints.txt (used by make and the image) pins each dependency of pyproject.toml and of its test
    extra to one version that the declared range allows."""
    import tomllib

    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name

    project = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    pins = {}
    for line in (REPO / "constraints.txt").read_text(encoding="utf-8").splitlines():
        if line and not line.startswith((" ", "#")):
            name, version = line.split("==")
            pins[canonicalize_name(name)] = version.strip()
    for spec in [*project["dependencies"], *project["optional-dependencies"]["test"]]:
        req = Requirement(spec)
        name = canonicalize_name(req.name)
        assert name in pins, f"{req.name} is not pinned in constraints.txt (make lock)"
        assert req.specifier.contains(pins[name]), f"{req.name}=={pins[name]} is outside {req.specifier}"
