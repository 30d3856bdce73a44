"""API keys and the audit log."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from app.schemas.common import Input, Name, Output, Page

Role = Literal["viewer", "planner", "dispatcher", "admin"]


class ApiKeyCreate(Input):
    name: Name
    role: Role


class ApiKeyPublic(Output):
    id: int
    name: str
    role: Role
    prefix: str
    created_at: datetime
    revoked_at: datetime | None


class ApiKeyCreated(ApiKeyPublic):
    """Returned once, on creation: `key` is the secret and is not stored."""

    key: str


class ApiKeysPublic(Page[ApiKeyPublic]):
    pass


class AuditEntryPublic(Output):
    id: int
    time: datetime
    api_key_id: int | None
    actor: str
    method: str
    path: str
    status_code: int


class AuditLogPublic(Page[AuditEntryPublic]):
    pass
