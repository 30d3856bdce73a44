"""API keys (created, looked up by SHA-256 of the secret, revoked) and the audit log."""

from __future__ import annotations

import hashlib
import secrets
from collections.abc import Sequence

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.errors import Conflict, Forbidden, Unauthorized
from app.models import ROLES, ApiKey, AuditEntry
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
    crud.commit(session, "key collision, try again")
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
    session.commit()
    return key


def record(session: Session, actor: tuple[int, str] | None, method: str, path: str, status_code: int) -> None:
    """One audit entry: `actor` is the (key id, key name) that made the request, None if no valid key."""
    session.add(
        AuditEntry(
            api_key_id=actor[0] if actor else None,
            actor=actor[1] if actor else "anonymous",
            method=method,
            path=path[:500],
            status_code=status_code,
        )
    )
    session.commit()


def list_audit(
    session: Session, offset: int, limit: int, api_key_id: int | None
) -> tuple[Sequence[AuditEntry], int]:
    stmt = select(AuditEntry).order_by(AuditEntry.id.desc())
    if api_key_id is not None:
        stmt = stmt.where(AuditEntry.api_key_id == api_key_id)
    return crud.page(session, stmt, offset, limit)
