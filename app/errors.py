"""Domain exceptions raised by services; `app.api.problems` maps each to one problem+json response."""

from __future__ import annotations


class DomainError(Exception):
    """A request the service understood but cannot carry out; `status` is its HTTP status."""

    status = 400
    title = "Bad request"

    def __init__(self, detail: str):
        super().__init__(detail)
        self.detail = detail


class NotFound(DomainError):
    status = 404
    title = "Not found"


class Conflict(DomainError):
    status = 409
    title = "Conflict"


class InvalidInput(DomainError):
    """Input that passed the schema but not the domain rules; `field` names what is at fault."""

    status = 422
    title = "Invalid input"

    def __init__(self, detail: str, field: str | None = None, problems: list[str] | None = None):
        super().__init__(detail)
        self.field = field
        self.problems = problems or []


class Unauthorized(DomainError):
    status = 401
    title = "Unauthorized"


class Forbidden(DomainError):
    status = 403
    title = "Forbidden"


class Unavailable(DomainError):
    """The service is up but cannot serve this now (the planner kernels are still loading, the database
    is unavailable); it is answered with a `Retry-After` of `retry_after_s` seconds."""

    status = 503
    title = "Service unavailable"
    retry_after_s = 5


class DatabaseUnavailable(Unavailable):
    """The database cannot be reached or used now (a lost connection, a locked or missing file)."""

    def __init__(self) -> None:
        super().__init__("the database is unavailable")


class SchemaOutdated(Exception):
    """The database schema is not at the newest migration; the service must not start on it."""
