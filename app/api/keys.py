"""/api-keys and /audit-log: for admins."""

from __future__ import annotations

from fastapi import APIRouter, status

from app.api.deps import Admin, IdFilter, IdPath, PageDep, SessionDep
from app.api.problems import READ_ERRORS, WRITE_ERRORS
from app.schemas.access import (
    ApiKeyCreate,
    ApiKeyCreated,
    ApiKeyPublic,
    ApiKeysPublic,
    AuditEntryPublic,
    AuditLogPublic,
    AuditRefusalPublic,
    AuditRefusalsPublic,
)
from app.services import access as service

router = APIRouter(tags=["access"])


@router.get("/api-keys", response_model=ApiKeysPublic, responses=READ_ERRORS)
def list_keys(session: SessionDep, _key: Admin, page: PageDep) -> ApiKeysPublic:
    rows, count = service.list_keys(session, page.offset, page.limit)
    return ApiKeysPublic(data=[ApiKeyPublic.model_validate(r) for r in rows], count=count)


@router.post(
    "/api-keys", response_model=ApiKeyCreated, status_code=status.HTTP_201_CREATED, responses=WRITE_ERRORS
)
def create_key(session: SessionDep, _key: Admin, body: ApiKeyCreate) -> ApiKeyCreated:
    """A new key; its secret is in this answer only."""
    key, secret = service.create_key(session, body.name, body.role)
    return ApiKeyCreated.model_validate({**ApiKeyPublic.model_validate(key).model_dump(), "key": secret})


@router.post("/api-keys/{key_id}/revoke", response_model=ApiKeyPublic, responses=WRITE_ERRORS)
def revoke_key(session: SessionDep, _key: Admin, key_id: IdPath) -> ApiKeyPublic:
    return ApiKeyPublic.model_validate(service.revoke_key(session, key_id))


@router.get("/audit-log", response_model=AuditLogPublic, responses=READ_ERRORS)
def audit_log(session: SessionDep, _key: Admin, page: PageDep, api_key_id: IdFilter = None) -> AuditLogPublic:
    """Mutating requests made with a valid key, newest first: who (key), what (method and path) and the
    status answered. Those refused without one are counted in /audit-log/refusals."""
    rows, count = service.list_audit(session, page.offset, page.limit, api_key_id)
    return AuditLogPublic(data=[AuditEntryPublic.model_validate(r) for r in rows], count=count)


@router.get("/audit-log/refusals", response_model=AuditRefusalsPublic, responses=READ_ERRORS)
def audit_refusals(session: SessionDep, _key: Admin, page: PageDep) -> AuditRefusalsPublic:
    """Mutating requests refused with no or an unknown key, or for too many requests: one row per client
    address and reason with a count, the latest first."""
    rows, count = service.list_refusals(session, page.offset, page.limit)
    return AuditRefusalsPublic(data=[AuditRefusalPublic.model_validate(r) for r in rows], count=count)
