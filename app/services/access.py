"""API keys (created, looked up by SHA-256 of the secret, revoked), the audit log and the refusals."""

from __future__ import annotations

import hashlib
import secrets
from collections.abc import Sequence

from sqlalchemy import select
from sqlalchemy.dialects import postgresql, sqlite
from sqlalchemy.orm import Session

from app.errors import Conflict, Forbidden, Unauthorized
from app.models import ROLES, ApiKey, AuditEntry
from app.models.access import AuditRefusal
from app.models.base import utcnow
from app.services import crud

KEY_PREFIX = "tp_"


def hash_key(secret: str) -> str:
    """Keys are 256-bit random tokens, so one SHA-256 suffices (no password stretching needed)."""
    return hashlib.sha256(secret.encode()).hexdigest()


def create_key(session: Session, name: str, role: str) -> tuple[ApiKey, str]:
    """A new key for `role`; returns the row and the secret, which is shown once and not stored."""
    if role not in ROLES:
        raise ValueError(f"role must be one of {', '.join(ROLES)}, got '{role}'")
    secret = KEY_PREFIX + secrets.token_urlsafe(32)
    key = ApiKey(name=name, role=role, prefix=secret[:10], key_hash=hash_key(secret))
    session.add(key)
    crud.flush(session, "key collision, try again")
    return key, secret


def authenticate(session: Session, secret: str | None) -> ApiKey:
    if not secret:
        raise Unauthorized("an API key is needed: send it in the X-API-Key header")
    key = session.scalar(select(ApiKey).where(ApiKey.key_hash == hash_key(secret)))
    if key is None or key.revoked_at is not None:
        raise Unauthorized("the API key is unknown or revoked")
    return key


def require_role(key: ApiKey, role: str) -> None:
    """Roles are ordered viewer < planner < dispatcher < admin; each may do what those below may."""
    if ROLES.index(key.role) < ROLES.index(role):
        raise Forbidden(f"this needs the {role} role; key '{key.name}' has the {key.role} role")


def list_keys(session: Session, offset: int, limit: int) -> tuple[Sequence[ApiKey], int]:
    return crud.page(session, select(ApiKey).order_by(ApiKey.id), offset, limit)


def revoke_key(session: Session, key_id: int) -> ApiKey:
    key = crud.get_or_404(session, ApiKey, key_id, "API key")
    if key.revoked_at is not None:
        raise Conflict(f"API key {key_id} is already revoked")
    key.revoked_at = utcnow()
    session.flush()
    return key


def record(session: Session, actor: tuple[int, str], method: str, path: str, status_code: int) -> None:
    """One audit entry: `actor` is the (key id, key name) that made the request."""
    session.add(
        AuditEntry(
            api_key_id=actor[0], actor=actor[1], method=method, path=path[:500], status_code=status_code
        )
    )
    session.flush()


def record_refusal(
    session: Session, client: str, reason: str, status_code: int, method: str, path: str
) -> None:
    """Count a refused request in the one row of its (client, reason): inserted the first time, then its
    count and last request updated in the same statement, so concurrent refusals never make a second."""
    now = utcnow()
    insert = postgresql.insert if session.get_bind().dialect.name == "postgresql" else sqlite.insert
    last = {"status_code": status_code, "last_time": now, "last_method": method, "last_path": path[:500]}
    stmt = insert(AuditRefusal).values(client=client[:100], reason=reason, count=1, first_time=now, **last)
    session.execute(
        stmt.on_conflict_do_update(
            index_elements=["client", "reason"], set_={"count": AuditRefusal.count + 1, **last}
        )
    )


def list_audit(
    session: Session, offset: int, limit: int, api_key_id: int | None
) -> tuple[Sequence[AuditEntry], int]:
    stmt = select(AuditEntry).order_by(AuditEntry.id.desc())
    if api_key_id is not None:
        stmt = stmt.where(AuditEntry.api_key_id == api_key_id)
    return crud.page(session, stmt, offset, limit)


def list_refusals(session: Session, offset: int, limit: int) -> tuple[Sequence[AuditRefusal], int]:
    stmt = select(AuditRefusal).order_by(AuditRefusal.last_time.desc(), AuditRefusal.id.desc())
    return crud.page(session, stmt, offset, limit)
