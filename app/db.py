"""Engine and sessions for the configured database, and the Alembic migrations that make its schema.

SQLite (the default, a file under ./var) gets foreign keys, WAL and a busy timeout so that the API and
planning jobs can share it; PostgreSQL gets a connect timeout, so that a server that went away is told
in seconds. The app never calls `metadata.create_all`.

Transactions are made at the edge: services only flush, and the request (`app.api.deps.get_session`), the
job or the command commits. Work a service hands on (a job to queue, a flight to start) waits for that
commit: `after_commit`."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import make_url
from sqlalchemy.exc import DBAPIError, InterfaceError, OperationalError
from sqlalchemy.exc import TimeoutError as PoolTimeout
from sqlalchemy.orm import Session, sessionmaker
from sqlalchemy.pool import NullPool

from app.errors import SchemaOutdated

MIGRATIONS = Path(__file__).resolve().parent / "migrations"  # inside the package: a wheel carries them
CONNECT_TIMEOUT_S = 5
ENGINE_TABLE_PREFIX = "procrastinate_"
# SQLite result codes (and their extended codes) that say the file cannot be used now, not that the
# statement is at fault: it cannot be opened, it stayed locked past the busy timeout, or its disk failed
SQLITE_UNAVAILABLE = ("SQLITE_CANTOPEN", "SQLITE_BUSY", "SQLITE_LOCKED", "SQLITE_IOERR", "SQLITE_FULL")


def make_engine(url: str, pooled: bool = True) -> Engine:
    """An engine for `url`; for an SQLite file its directory is created. An engine not `pooled` keeps no
    idle connection (a planning process: an outage then leaves no stale connection behind)."""
    parsed = make_url(url)
    pool: dict[str, Any] = {} if pooled else {"poolclass": NullPool}
    if parsed.get_backend_name() != "sqlite":
        connect_args: dict[str, Any] = {}
        if parsed.get_backend_name() == "postgresql" and "connect_timeout" not in parsed.query:
            connect_args["connect_timeout"] = CONNECT_TIMEOUT_S
        if pooled:
            pool.update(pool_pre_ping=True, pool_size=10, max_overflow=20)
        return create_engine(url, connect_args=connect_args, **pool)
    if parsed.database and parsed.database != ":memory:":
        Path(parsed.database).parent.mkdir(parents=True, exist_ok=True)
    engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 30}, **pool)
    event.listen(engine, "connect", _sqlite_pragmas)
    return engine


def _sqlite_pragmas(dbapi_conn: Any, _record: Any) -> None:
    cur = dbapi_conn.cursor()
    cur.execute("PRAGMA foreign_keys=ON")
    cur.execute("PRAGMA journal_mode=WAL")
    cur.execute("PRAGMA busy_timeout=30000")
    cur.close()


def database_unavailable(exc: BaseException) -> bool:
    """Whether `exc` says the database cannot be reached or used now (worth a retry), rather than that a
    statement or a value is at fault: a lost or refused connection, a pool with no free connection, or
    an SQLite file that cannot be opened or stayed locked."""
    if isinstance(exc, PoolTimeout):
        return True
    if not isinstance(exc, DBAPIError):
        return False
    if exc.connection_invalidated:
        return True
    errorname = getattr(exc.orig, "sqlite_errorname", None)
    if errorname is not None:
        return str(errorname).startswith(SQLITE_UNAVAILABLE)
    return isinstance(exc, OperationalError | InterfaceError)


def ours(_object: Any, name: str | None, type_: str, _reflected: bool, _compare_to: Any) -> bool:
    """Alembic's `include_object`: the job engine's tables (migration 0010) are not our models'."""
    return not (type_ == "table" and (name or "").startswith(ENGINE_TABLE_PREFIX))


_AFTER_COMMIT = "towerpatrol.after_commit"


def after_commit(session: Session, action: Callable[[], None]) -> None:
    """Run `action` once `session`'s transaction commits, never if it rolls back: a job is queued only
    when what it reads is stored."""
    session.info.setdefault(_AFTER_COMMIT, []).append(action)


@event.listens_for(Session, "after_commit")
def _committed(session: Session) -> None:
    for action in session.info.pop(_AFTER_COMMIT, []):
        action()


@event.listens_for(Session, "after_rollback")
def _rolled_back(session: Session) -> None:
    session.info.pop(_AFTER_COMMIT, None)


def session_factory(engine: Engine) -> sessionmaker[Session]:
    return sessionmaker(engine, expire_on_commit=False)


def alembic_config(url: str) -> Config:
    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    cfg.set_main_option("sqlalchemy.url", url.replace("%", "%%"))
    return cfg


def upgrade(url: str, revision: str = "head") -> None:
    command.upgrade(alembic_config(url), revision)


def downgrade(url: str, revision: str) -> None:
    command.downgrade(alembic_config(url), revision)


def head_revision() -> str | None:
    return ScriptDirectory.from_config(alembic_config("sqlite://")).get_current_head()


def current_revision(engine: Engine) -> str | None:
    with engine.connect() as conn:
        return MigrationContext.configure(conn).get_current_revision()


def session_revision(session: Session) -> str | None:
    return MigrationContext.configure(session.connection()).get_current_revision()


def check_schema(engine: Engine) -> None:
    """Raise `SchemaOutdated` unless the database is at the newest migration."""
    current, head = current_revision(engine), head_revision()
    if current != head:
        raise SchemaOutdated(
            f"database schema is at revision {current or 'none (empty database)'}, the code needs {head}: "
            "run `towerpatrol db upgrade` first"
        )
