"""Request and response schemas (pydantic), kept apart from the ORM models."""
