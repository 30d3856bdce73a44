"""Landing pads held by vehicles: the database's word that no two vehicles occupy one pad at once.

A vehicle holds the pad it stands on (`bound` false) and, once cleared to fly a sortie, the pad it will
land on (`bound` true) until it lands there. UNIQUE (hangar_id, slot) with slots 0..pads-1 is what stops
two vehicles, of any replica, being cleared onto one pad (`app.services.pads`)."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import Boolean, ForeignKey, Integer, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from app.models.base import Base, UTCDateTime, utcnow


class PadClaim(Base):
    __tablename__ = "pad_claims"
    __table_args__ = (UniqueConstraint("hangar_id", "slot"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    hangar_id: Mapped[int] = mapped_column(ForeignKey("hangars.id", ondelete="CASCADE"), index=True)
    slot: Mapped[int] = mapped_column(Integer)
    """0..pads-1; a vehicle that landed on a full hangar (an emergency) takes the next number beyond."""
    vehicle_id: Mapped[int] = mapped_column(ForeignKey("vehicles.id", ondelete="CASCADE"), index=True)
    bound: Mapped[bool] = mapped_column(Boolean, default=False)
    claimed_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
