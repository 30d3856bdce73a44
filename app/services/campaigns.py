"""Campaigns: a line flown by a fleet over days, each day within a flight window of the line's local time.

Planning a day makes a fleet plan (`app.services.fleet_plans`) of the towers due that day by the
campaign's revisit rule (`planner.fleet.campaign`), from the hangars the vehicles stand in, cut into the
campaign's remaining days: its first day's sorties are the vehicles' plans to dispatch, the later days
a forecast. A tower's last inspection is the day (local) a dispatch of the line last reported it
inspected, so the nightly schedule (a `Schedule` with the campaign) plans the next day from what was
actually flown.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from datetime import date, datetime, time, timedelta
from zoneinfo import ZoneInfo

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.errors import InvalidInput
from app.jobs.queue import JobQueue
from app.models import Campaign, Dispatch, Line, Plan, Schedule, UavProfile
from app.schemas.campaign import CampaignCreate, CampaignDay
from app.schemas.fleet_plan import FleetPlanCreate
from app.services import crud, fleet_plans, plan_views
from app.services import lines as line_service
from planner.fleet.campaign import due_towers

SOLVER = "hgs"


def window(campaign: Campaign, day: date) -> tuple[datetime, datetime]:
    """When the flight window opens and closes on the local date `day` (aware datetimes, the line's zone;
    a daylight-saving change makes that day's window an hour longer or shorter)."""
    zone = ZoneInfo(campaign.time_zone)
    opens, closes = (time.fromisoformat(t) for t in (campaign.window_start, campaign.window_end))
    return datetime.combine(day, opens, zone), datetime.combine(day, closes, zone)


def dates(campaign: Campaign, first: date) -> list[date]:
    end = campaign.start_date + timedelta(days=campaign.days)
    return [first + timedelta(days=k) for k in range((end - first).days)]


def last_inspections(session: Session, campaign: Campaign) -> dict[str, date]:
    """Each tower (by number) of the line's last inspection: the local date of the latest dispatch of a
    plan of the line that reported it inspected."""
    zone = ZoneInfo(campaign.time_zone)
    rows = session.execute(
        select(Dispatch.state, Dispatch.updated_at)
        .join(Plan, Plan.id == Dispatch.plan_id)
        .where(Plan.line_id == campaign.line_id)
    )
    last: dict[str, date] = {}
    for state, when in rows:
        day = when.astimezone(zone).date()
        for tower in (state or {}).get("inspected", []):
            if str(tower) not in last or last[str(tower)] < day:
                last[str(tower)] = day
    return last


def due_by(session: Session, campaign: Campaign) -> Callable[[date], list[str]]:
    """The line's towers due on a day by the campaign's revisit rule, most overdue first; the towers,
    their risk and their last inspections are read once, for every day asked."""
    towers = line_service.line_towers(session, campaign.line_id)
    risk = line_service.latest_risk(session, [t.id for t in towers])
    p = {str(t.number): (risk[t.id].p_high if t.id in risk else 1.0) for t in towers}
    last: dict[str, date | None] = dict(last_inspections(session, campaign))
    rule = [(float(least), int(days)) for least, days in campaign.revisit]
    return lambda day: due_towers(last, p, day, rule)


def create_campaign(
    session: Session, data: CampaignCreate, queue: JobQueue, replica: str, swap_s: float
) -> tuple[Campaign, Plan | None]:
    """Store the campaign and its nightly schedule and plan its first day (None: nothing is due)."""
    crud.require_ref(session, Line, data.line_id, "line_id", "line")
    crud.require_ref(session, UavProfile, data.uav_profile_id, "uav_profile_id", "UAV profile")
    fleet_plans.fleet_vehicles(session, data.vehicle_ids, data.uav_profile_id)
    values = data.model_dump(exclude={"nightly_cron"})
    values["revisit"] = [list(step) for step in data.revisit]
    campaign = Campaign(**values)
    session.add(campaign)
    crud.flush(session, f"a campaign named '{data.name}' exists")
    session.add(
        Schedule(
            line_id=data.line_id,
            uav_profile_id=data.uav_profile_id,
            cron=data.nightly_cron,
            alpha=data.alpha,
            beta=data.beta,
            risk_term=data.risk_term,
            solver=SOLVER,
            time_limit_s=data.time_limit_s,
            campaign_id=campaign.id,
        )
    )
    return campaign, plan_day(session, campaign, data.start_date, queue, replica, swap_s)


def plan_day(
    session: Session, campaign: Campaign, day: date, queue: JobQueue, replica: str, swap_s: float
) -> Plan | None:
    """Queue the fleet plan of the towers due on `day`, from the hangars the vehicles stand in, over
    the campaign's days from `day` on; None when no tower is due."""
    left = dates(campaign, day)
    if day < campaign.start_date or not left:
        end = campaign.start_date + timedelta(days=campaign.days - 1)
        raise InvalidInput(
            f"day: {day} is outside campaign {campaign.id} ({campaign.start_date} to {end})", "day"
        )
    due = due_by(session, campaign)(day)
    if not due:
        return None
    opens, closes = window(campaign, day)
    request = FleetPlanCreate(
        line_id=campaign.line_id,
        uav_profile_id=campaign.uav_profile_id,
        vehicle_ids=list(campaign.vehicle_ids),
        alpha=campaign.alpha,
        beta=campaign.beta,
        risk_term=campaign.risk_term,  # type: ignore[arg-type]
        solver=SOLVER,
        time_limit_s=campaign.time_limit_s,
        max_iterations=campaign.max_iterations,
    )
    spec = {
        "campaign_id": campaign.id,
        "window_s": (closes - opens).total_seconds(),
        "dates": [d.isoformat() for d in left],
        "sorties_per_day": campaign.sorties_per_day,
    }
    plan = fleet_plans.create_fleet_plan(session, request, queue, replica, swap_s, campaign=spec, towers=due)
    plan.campaign_id, plan.campaign_day = campaign.id, day
    session.flush()
    return plan


def next_day(campaign: Campaign, now: datetime) -> date:
    """The first local date whose flight window has not opened by `now`."""
    day = now.astimezone(ZoneInfo(campaign.time_zone)).date()
    return day if window(campaign, day)[0] > now else day + timedelta(days=1)


def list_campaigns(
    session: Session, offset: int, limit: int, line_id: int | None
) -> tuple[Sequence[Campaign], int]:
    stmt = select(Campaign).order_by(Campaign.id)
    if line_id is not None:
        stmt = stmt.where(Campaign.line_id == line_id)
    return crud.page(session, stmt, offset, limit)


def get_campaign(session: Session, campaign_id: int) -> Campaign:
    return crud.get_or_404(session, Campaign, campaign_id, "campaign")


def schedule_of(session: Session, campaign_id: int) -> int | None:
    return session.scalar(select(Schedule.id).where(Schedule.campaign_id == campaign_id))


def delete_campaign(session: Session, campaign_id: int) -> None:
    crud.delete(session, get_campaign(session, campaign_id), f"campaign {campaign_id}")


def calendar(session: Session, campaign: Campaign, today: date) -> list[CampaignDay]:
    """Every day of the campaign: what the newest plan made on or before it flies that day, what
    that day's dispatches flew, and (from today on) how many towers are due."""
    made = list(
        session.scalars(
            select(Plan)
            .where(Plan.campaign_id == campaign.id, Plan.fleet_plan_id.is_(None))
            .order_by(Plan.campaign_day, Plan.id)
        )
    )
    due_on = due_by(session, campaign)
    out = []
    for day in dates(campaign, campaign.start_date):
        opens, closes = window(campaign, day)
        newest = [p for p in made if p.campaign_day is not None and p.campaign_day <= day]
        planned_sorties = planned_towers = 0
        plan_id = None
        parts: list[Plan] = []
        if newest:
            result = plan_views.result_of(newest[-1])
            if result is not None and result.fleet is not None and day.isoformat() in result.fleet.days:
                index = result.fleet.days.index(day.isoformat())
                mine = [s for s in result.sorties if s.day == index]
                planned_sorties, planned_towers = len(mine), sum(len(s.towers) for s in mine)
        made_today = [p for p in made if p.campaign_day == day]
        if made_today:
            plan_id = made_today[-1].id
            parts = fleet_plans.vehicle_plans(session, plan_id)
        flights = list(
            session.scalars(
                select(Dispatch).where(Dispatch.plan_id.in_([p.id for p in parts])).order_by(Dispatch.id)
            )
        )
        out.append(
            CampaignDay(
                date=day,
                window_opens=opens,
                window_closes=closes,
                plan_id=plan_id,
                planned_sorties=planned_sorties,
                planned_towers=planned_towers,
                vehicle_plan_ids=[p.id for p in parts],
                dispatch_ids=[d.id for d in flights],
                flown_towers=sum(len((d.state or {}).get("inspected", [])) for d in flights),
                due_towers=None if day < today else len(due_on(day)),
            )
        )
    return out
