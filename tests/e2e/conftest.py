"""The service fixtures of tests/app (a migrated SQLite database, an app with a key per role), shared."""

from tests.app.conftest import api, db_url, empty_db_url

__all__ = ["api", "db_url", "empty_db_url"]
