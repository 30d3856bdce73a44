"""The service's one configuration object, read from `TOWERPATROL_*` environment variables."""

from __future__ import annotations

import socket
from functools import lru_cache

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """Where the database is, how big a request may be, and how jobs and the scheduler run."""

    model_config = SettingsConfigDict(env_prefix="TOWERPATROL_", extra="ignore")

    database_url: str = "sqlite:///./var/towerpatrol.db"
    max_body_bytes: int = Field(default=8 * 1024 * 1024, ge=1024)
    job_workers: int = Field(default=1, ge=1)
    replica_name: str = Field(default_factory=socket.gethostname, min_length=1)
    scheduler_enabled: bool = True
    scheduler_tick_s: float = Field(default=30.0, gt=0)
    progress_interval_s: float = Field(default=0.5, ge=0)
    hangar_swap_s: float = Field(default=0.0, ge=0)
    vehicle_connect_timeout_s: float = Field(default=15.0, gt=0)
    telemetry_interval_s: float = Field(default=1.0, ge=0)


@lru_cache
def get_settings() -> Settings:
    return Settings()
