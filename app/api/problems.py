"""The one mapping from errors to RFC 9457 problem+json responses."""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import DBAPIError, IntegrityError
from sqlalchemy.exc import TimeoutError as PoolTimeout
from starlette.exceptions import HTTPException as StarletteHTTPException

from app.db import database_unavailable
from app.errors import DatabaseUnavailable, DomainError, InvalidInput, Unavailable
from app.schemas.common import Problem

log = logging.getLogger(__name__)
MEDIA_TYPE = "application/problem+json"


def problem(
    status: int, title: str, detail: str, request: Request | None = None, **extra: Any
) -> JSONResponse:
    body = Problem(
        title=title, status=status, detail=detail, instance=request.url.path if request else None, **extra
    )
    return JSONResponse(body.model_dump(exclude_none=True), status_code=status, media_type=MEDIA_TYPE)


def _field(loc: tuple[int | str, ...]) -> str:
    return ".".join(str(p) for p in loc)


async def _domain(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, DomainError)
    extra: dict[str, Any] = {}
    if isinstance(exc, InvalidInput):
        errors = [{"field": exc.field or "body", "message": exc.detail}]
        errors += [{"field": exc.field or "body", "message": p} for p in exc.problems]
        extra["errors"] = errors
    response = problem(exc.status, exc.title, exc.detail, request, **extra)
    if exc.status == 401:
        response.headers["WWW-Authenticate"] = "X-API-Key"
    if isinstance(exc, Unavailable):
        response.headers["Retry-After"] = str(exc.retry_after_s)
    return response


PLACES = {"body": "the body", "query": "query parameter", "path": "path parameter", "header": "header"}


def _message(error: dict[str, Any]) -> str:
    """A validation error as a person reads it: pydantic's "Value error, " prefix dropped; a body that
    is not JSON said so, with where it breaks (pydantic names that place "body.13", the character)."""
    if error["type"] == "json_invalid":
        reason = str(error.get("ctx", {}).get("error", "it does not parse")).rstrip(".")
        at = error["loc"][1] if len(error["loc"]) > 1 else None
        return f"the body is not valid JSON: {reason}" + ("" if at is None else f" at character {at}")
    if error["type"] == "extra_forbidden":
        return "unknown field: not one this request takes"
    if error["type"] == "missing":
        return "required, and missing"
    return str(error["msg"]).removeprefix("Value error, ")


def _named(loc: tuple[int | str, ...]) -> str:
    """Where a validation error is, for the detail: a body field by its own name ("cron"), a query or
    path parameter said as one ("query parameter limit")."""
    where, *rest = loc or ("body",)
    name = ".".join(str(p) for p in rest)
    if where == "body":
        return name or "body"
    return f"{PLACES.get(str(where), str(where))} {name}".strip()


async def _validation(request: Request, exc: Exception) -> JSONResponse:
    """422 whose `errors` name each field by its place (`body.cron`) and whose `detail` reads for a
    person: "cron: '61 * * * *' is not …", "the body is not valid JSON: …"."""
    assert isinstance(exc, RequestValidationError)
    found = list(exc.errors())
    if any(e["type"] == "json_invalid" for e in found):
        found = [e for e in found if e["type"] == "json_invalid"][:1]
        errors = [{"field": "body", "message": _message(found[0])}]
        return problem(422, "Invalid input", errors[0]["message"], request, errors=errors)
    errors = [{"field": _field(tuple(e["loc"])), "message": _message(e)} for e in found]
    said = [(_named(tuple(e["loc"])), _message(e)) for e in found]
    detail = "; ".join(m if n == "body" else f"{n}: {m}" for n, m in said[:5])
    if len(said) > 5:
        detail += f"; and {len(said) - 5} more (see errors)"
    return problem(422, "Invalid input", detail, request, errors=errors)


async def _http(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    response = problem(exc.status_code, str(exc.detail), str(exc.detail), request)
    if exc.headers:
        response.headers.update(exc.headers)
    return response


async def _integrity(request: Request, exc: Exception) -> JSONResponse:
    log.warning("constraint violated by %s %s: %s", request.method, request.url.path, exc)
    return problem(
        409, "Conflict", "the request conflicts with stored data (a constraint of the database)", request
    )


async def _database(request: Request, exc: Exception) -> JSONResponse:
    """A database that cannot be reached or used now is 503 with `Retry-After`; any other database
    error is a value of the request it refused, 422."""
    if database_unavailable(exc):
        log.warning("database unavailable on %s %s: %s", request.method, request.url.path, exc)
        return await _domain(request, DatabaseUnavailable())
    log.warning("database refused %s %s: %s", request.method, request.url.path, exc)
    return problem(422, "Invalid input", "the database could not store a value of this request", request)


async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.exception("unexpected error on %s %s", request.method, request.url.path)
    return problem(500, "Internal error", "an unexpected error occurred; it was logged", request)


def install(app: FastAPI) -> None:
    app.add_exception_handler(DomainError, _domain)
    app.add_exception_handler(RequestValidationError, _validation)
    app.add_exception_handler(StarletteHTTPException, _http)
    app.add_exception_handler(IntegrityError, _integrity)
    app.add_exception_handler(DBAPIError, _database)
    app.add_exception_handler(PoolTimeout, _database)
    app.add_exception_handler(Exception, _unexpected)


PROBLEM_SCHEMA: dict[str, Any] = {
    "type": "object",
    "required": ["type", "title", "status", "detail"],
    "properties": {
        "type": {"type": "string"},
        "title": {"type": "string"},
        "status": {"type": "integer"},
        "detail": {"type": "string"},
        "instance": {"type": "string"},
        "errors": {
            "type": "array",
            "items": {
                "type": "object",
                "required": ["field", "message"],
                "properties": {"field": {"type": "string"}, "message": {"type": "string"}},
            },
        },
    },
}


def _content(description: str) -> dict[str, Any]:
    return {"description": description, "content": {MEDIA_TYPE: {"schema": PROBLEM_SCHEMA}}}


READ_ERRORS: dict[int | str, dict[str, Any]] = {
    401: _content("no or unknown API key"),
    403: _content("the key's role may not do this"),
    404: _content("no such resource"),
    422: _content("invalid input; `errors` names each field at fault"),
    429: _content("too many requests from this key or address; try again after `Retry-After` seconds"),
    503: _content("the database is unavailable; try again after `Retry-After` seconds"),
}
NOT_READY: dict[int | str, dict[str, Any]] = {
    503: _content(
        "not ready: the planner kernels are still loading (or failed to load), or the database is "
        "unavailable, said in `detail`; try again after `Retry-After` seconds"
    ),
}
WRITE_ERRORS: dict[int | str, dict[str, Any]] = {
    **READ_ERRORS,
    400: _content("the body could not be parsed (broken JSON, multipart or encoding)"),
    409: _content("conflicts with stored data"),
    413: _content("request body too large"),
}
