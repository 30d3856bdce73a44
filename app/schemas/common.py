"""Pieces every resource schema shares: strict input models, pages, and the problem+json body."""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Generic, TypeVar
from zoneinfo import available_timezones

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    GetJsonSchemaHandler,
    ValidationInfo,
    field_validator,
)
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import CoreSchema


def storable(text: str) -> str:
    """Reject text that a database cannot store: NUL characters and lone surrogates."""
    if "\x00" in text:
        raise ValueError("must not contain NUL characters")
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        raise ValueError("must be valid Unicode (no lone surrogates)") from None
    return text


def not_bool(value: object) -> object:
    """Reject `true`/`false` where a number is wanted (pydantic would take them as 1 and 0)."""
    if isinstance(value, bool):
        raise ValueError("must be a number, not a boolean")
    return value


def time_zone(name: str) -> str:
    """An IANA time zone name, or a message that says what one looks like."""
    if name not in available_timezones():
        raise ValueError(f"'{name}' is not an IANA time zone (e.g. America/La_Paz, Europe/Madrid, UTC)")
    return name


Storable = AfterValidator(storable)
NotBool = BeforeValidator(not_bool)
Name = Annotated[str, Field(min_length=1, max_length=200), Storable]
Lat = Annotated[float, Field(ge=-90, le=90), NotBool]
Lon = Annotated[float, Field(ge=-180, le=180), NotBool]
Id = Annotated[int, Field(ge=1, le=2**31 - 1), NotBool]
TimeZone = Annotated[str, Field(min_length=1, max_length=64), Storable, AfterValidator(time_zone)]


class Input(BaseModel):
    """Request bodies: unknown fields and non-finite numbers are rejected; an enum field holds its plain
    value (the string the database stores), not the member."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, use_enum_values=True)


class Patch(Input):
    """PATCH bodies: only the fields given change; `null` only where the column may be empty (`nullable`),
    and the OpenAPI schema says so: the other fields may be left out but are not nullable."""

    nullable: ClassVar[frozenset[str]] = frozenset()

    @field_validator("*")
    @classmethod
    def _no_null_for_required(cls, value: Any, info: ValidationInfo) -> Any:
        if value is None and info.field_name not in cls.nullable:
            raise ValueError("may not be null")
        return value

    @classmethod
    def __get_pydantic_json_schema__(
        cls, core_schema: CoreSchema, handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        schema = handler(core_schema)
        for name, prop in handler.resolve_ref_schema(schema).get("properties", {}).items():
            variants = [v for v in prop.get("anyOf", []) if v != {"type": "null"}]
            if name not in cls.nullable and len(variants) == 1 and len(prop["anyOf"]) == 2:
                del prop["anyOf"]
                prop.pop("default", None)
                prop.update(variants[0])
        return schema

    def changes(self) -> dict[str, Any]:
        return self.model_dump(exclude_unset=True)


class Output(BaseModel):
    model_config = ConfigDict(from_attributes=True)


T = TypeVar("T")


class Page(BaseModel, Generic[T]):
    """One page of a collection: `count` is the total number matching the filters."""

    data: list[T]
    count: int


class FieldProblem(BaseModel):
    field: str
    message: str


class Problem(BaseModel):
    """RFC 9457 problem details; `errors` lists the fields at fault for invalid input."""

    type: str = "about:blank"
    title: str
    status: int
    detail: str
    instance: str | None = None
    errors: list[FieldProblem] | None = None


class GeoJSON(BaseModel):
    """A GeoJSON FeatureCollection (RFC 7946)."""

    model_config = ConfigDict(extra="allow")

    type: str
    features: list[dict[str, Any]]
