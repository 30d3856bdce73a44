"""Which vehicle holds which landing pad (`app.models.pad`): a vehicle stands on one, and is cleared to
fly a sortie only once a pad of the hangar it lands at is its own, so that no two vehicles ever meet on
one pad, whichever replica flies them. Written through `app.services.vehicle_state` (where a vehicle
stands) and by a dispatch's gate before each take-off (`clear_to_land`)."""

from __future__ import annotations

from sqlalchemy import delete, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.models import Hangar, PadClaim, Vehicle


def _take(session: Session, vehicle_id: int, hangar_id: int, bound: bool, slots: range) -> bool:
    """Insert the vehicle's claim on the first free slot of `slots`; False when all are held."""
    held = set(session.scalars(select(PadClaim.slot).where(PadClaim.hangar_id == hangar_id)))
    for slot in (s for s in slots if s not in held):
        try:
            with session.begin_nested():
                session.add(PadClaim(hangar_id=hangar_id, slot=slot, vehicle_id=vehicle_id, bound=bound))
            return True
        except IntegrityError:  # another vehicle took it since it was read
            continue
    return False


def stand(session: Session, vehicle_id: int, hangar_id: int | None) -> None:
    """The vehicle stands in `hangar_id` (None: in none): its claims become one pad there, the one it
    was cleared onto if any, else a free one, else one beyond the pads (it is there, full or not)."""
    claims = list(session.scalars(select(PadClaim).where(PadClaim.vehicle_id == vehicle_id)))
    keep = next((c for c in claims if c.hangar_id == hangar_id), None)
    for c in claims:
        if c is not keep:
            session.delete(c)
    session.flush()
    if keep is not None:
        keep.bound = False
    elif hangar_id is not None:
        pads = session.scalar(select(Hangar.pads).where(Hangar.id == hangar_id)) or 1
        if not _take(session, vehicle_id, hangar_id, False, range(pads)):
            top = session.scalar(
                select(PadClaim.slot)
                .where(PadClaim.hangar_id == hangar_id)
                .order_by(PadClaim.slot.desc())
                .limit(1)
            )
            _take(session, vehicle_id, hangar_id, False, range((top or 0) + 1, (top or 0) + 1000))
    session.flush()


def took_off(session: Session, vehicle_id: int) -> None:
    """The vehicle left the pad it stood on; the one it was cleared onto stays its own."""
    session.execute(delete(PadClaim).where(PadClaim.vehicle_id == vehicle_id, PadClaim.bound.is_(False)))


def clear_to_land(session: Session, vehicle_id: int, hangar_id: int) -> str | None:
    """Claim a pad of `hangar_id` for the vehicle's next landing (its own already if it stands or was
    cleared there): None once it holds one, else who holds them all."""
    mine = session.scalar(
        select(PadClaim.id).where(PadClaim.vehicle_id == vehicle_id, PadClaim.hangar_id == hangar_id)
    )
    if mine is not None:
        return None
    hangar = session.get_one(Hangar, hangar_id)
    # an earlier clearance onto another hangar (a sortie that did not fly) lapses
    session.execute(delete(PadClaim).where(PadClaim.vehicle_id == vehicle_id, PadClaim.bound.is_(True)))
    if _take(session, vehicle_id, hangar_id, True, range(hangar.pads)):
        return None
    holders = session.scalars(
        select(Vehicle.name)
        .join(PadClaim, PadClaim.vehicle_id == Vehicle.id)
        .where(PadClaim.hangar_id == hangar_id)
    )
    return f"hangar '{hangar.name}' has {hangar.pads} pad(s), held by {', '.join(holders)}"
