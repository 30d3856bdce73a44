"""API keys, the audit log and the refusals."""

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


class AuditRefusalPublic(Output):
    """Mutating requests from `client` refused for `reason` before a key answered for them: how many,
    the first and last time, and the last one's method, path and status."""

    id: int
    client: str
    reason: str
    status_code: int
    count: int
    first_time: datetime
    last_time: datetime
    last_method: str
    last_path: str


class AuditRefusalsPublic(Page[AuditRefusalPublic]):
    pass
