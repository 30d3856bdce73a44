"""The service's one configuration object, read from `TOWERPATROL_*` environment variables."""

from __future__ import annotations

import socket
from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

PLANNING_NICENESS = 19
"""How far below the service's CPU priority planning processes run by default: the lowest priority, so
requests and the flights the service follows are served first while plans take every core."""


class Settings(BaseSettings):
    """Where the database is, how big and how frequent requests may be, and how jobs and the scheduler run."""

    model_config = SettingsConfigDict(env_prefix="TOWERPATROL_", extra="ignore")

    database_url: str = "sqlite:///./var/towerpatrol.db"
    # Where jobs run (README "Where jobs run"): "local" plans in planning processes of the service
    # (app.jobs.local; SQLite, `make run`); "procrastinate" defers them to `towerpatrol worker`
    # processes through PostgreSQL (app.jobs.engine), and the service plans nothing itself.
    job_engine: Literal["local", "procrastinate"] = "local"
    # the engine's workers: heartbeat, when a worker without one counts as stopped and its jobs are
    # retried, how often a plan is tried, and the tick's cron (a sixth field counts seconds)
    heartbeat_s: float = Field(default=10.0, gt=0)
    stalled_after_s: float = Field(default=30.0, gt=0)
    plan_attempts: int = Field(default=2, ge=1)
    tick_cron: str = "* * * * *"
    # flights a dispatch worker follows at once (each holds a MAVLink link and waits on it)
    dispatch_flights: int = Field(default=16, ge=1)
    max_body_bytes: int = Field(default=8 * 1024 * 1024, ge=1024)
    job_workers: int = Field(default=1, ge=1)
    planning_niceness: int = Field(default=PLANNING_NICENESS, ge=0, le=19)
    replica_name: str = Field(default_factory=socket.gethostname, min_length=1)
    scheduler_enabled: bool = True
    scheduler_tick_s: float = Field(default=30.0, gt=0)
    progress_interval_s: float = Field(default=0.5, ge=0)
    # how often the job queue settles plans whose job a database outage cut short (app.jobs.local)
    job_sweep_s: float = Field(default=10.0, gt=0)
    hangar_swap_s: float = Field(default=0.0, ge=0)
    vehicle_connect_timeout_s: float = Field(default=15.0, gt=0)
    telemetry_interval_s: float = Field(default=1.0, ge=0)
    # The dispatch's weather gate (app.weather, mission.weather): before each sortie the forecast at the
    # departure hangar is checked against the limits; worse holds the sortie on the ground. "none" (no
    # gate) suits tests, the demo and sites without a forecast; "file" reads `weather_file` (Open-Meteo
    # JSON or CSV) for a site without internet. The limits suit a small quadrotor (about 2 kg).
    weather_provider: Literal["none", "open-meteo", "file"] = "none"
    weather_file: Path | None = None
    weather_url: str = "https://api.open-meteo.com/v1/forecast"
    weather_max_wind_mps: float = Field(default=10.0, gt=0)
    weather_max_gust_mps: float = Field(default=15.0, gt=0)
    weather_max_precipitation_mm_h: float = Field(default=0.5, ge=0)
    weather_poll_s: float = Field(default=60.0, gt=0)
    weather_timeout_s: float = Field(default=3600.0, ge=0)
    link_timeout_s: float = Field(default=20.0, gt=0)
    link_wait_s: float = Field(default=600.0, ge=0)
    # Requests a minute each API key, and each client address, may make (0: no limit); counted in each
    # process. 1200 leaves a dashboard polling a plan every 300 ms six times the room it needs.
    rate_limit_per_minute: int = Field(default=1200, ge=0)
    # The dashboard map's basemap (GET /dashboard/config.json): an XYZ raster tile URL template with
    # {z}, {x} and {y} (or {-y}), and the credit its provider asks for. Unset, the map draws the bundled
    # Natural Earth country outlines only, which need no network.
    basemap_url: str | None = None
    basemap_attribution: str = ""

    @model_validator(mode="after")
    def _engine_on_postgresql(self) -> Settings:
        if self.job_engine == "procrastinate" and not self.database_url.startswith("postgresql"):
            raise ValueError(
                "TOWERPATROL_JOB_ENGINE=procrastinate needs a PostgreSQL TOWERPATROL_DATABASE_URL "
                "(postgresql+psycopg://...); on SQLite jobs run in the service (job_engine local)"
            )
        return self

    @model_validator(mode="after")
    def _basemap_a_tile_template(self) -> Settings:
        url = self.basemap_url
        if not url:
            self.basemap_url = None  # TOWERPATROL_BASEMAP_URL= (empty) is unset too
            return self
        placed = "{z}" in url and "{x}" in url and ("{y}" in url or "{-y}" in url)
        if not placed or not url.startswith(("http://", "https://", "/")):
            raise ValueError(
                f"TOWERPATROL_BASEMAP_URL {url!r} is no XYZ tile template: it needs an http(s) URL or a "
                "path on this service, with {z}, {x} and {y} (or {-y}) in it"
            )
        return self

    @model_validator(mode="after")
    def _weather_file_given(self) -> Settings:
        if self.weather_provider == "file" and self.weather_file is None:
            raise ValueError(
                "TOWERPATROL_WEATHER_PROVIDER=file needs TOWERPATROL_WEATHER_FILE, the forecast file "
                "(Open-Meteo JSON or CSV)"
            )
        return self


@lru_cache
def get_settings() -> Settings:
    return Settings()
