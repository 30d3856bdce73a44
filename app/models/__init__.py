"""ORM models; importing this package registers every table on `Base.metadata` (Alembic reads it)."""

from app.models.access import ROLES, ApiKey, AuditEntry
from app.models.base import Base
from app.models.campaign import Campaign
from app.models.dispatch import Dispatch, DispatchEvent
from app.models.fleet import UavProfile, Vehicle
from app.models.hangar import Hangar
from app.models.line import Line, Tower
from app.models.pad import PadClaim
from app.models.plan import Plan
from app.models.risk import RiskAssessment, RiskModel, RiskRecord, TrainingRun
from app.models.schedule import Schedule, ScheduleRun
from app.models.siting import SitingRun
from app.models.terrain import TerrainRaster

__all__ = [
    "ROLES",
    "ApiKey",
    "AuditEntry",
    "Base",
    "Campaign",
    "Dispatch",
    "DispatchEvent",
    "Hangar",
    "Line",
    "PadClaim",
    "Plan",
    "RiskAssessment",
    "RiskModel",
    "RiskRecord",
    "Schedule",
    "ScheduleRun",
    "SitingRun",
    "TerrainRaster",
    "Tower",
    "TrainingRun",
    "UavProfile",
    "Vehicle",
]
