"""Text filters of list routes: refused with 422 (naming the query parameter) when a database could not
store them, e.g. a NUL character, which PostgreSQL rejects in text."""

from __future__ import annotations

from typing import Annotated

from fastapi import Query

from app.schemas.common import Storable

NameFilter = Annotated[str | None, Query(max_length=200, description="a part of the name"), Storable]
VersionFilter = Annotated[str | None, Query(max_length=100), Storable]
