"""/campaigns: a line flown by a fleet over days; each day's plan, and the calendar of what flies, what
flew and what is due."""

from __future__ import annotations

from datetime import UTC, datetime
from zoneinfo import ZoneInfo

from fastapi import APIRouter, Request, Response, status
from sqlalchemy.orm import Session

from app.api.deps import IdFilter, IdPath, PageDep, Planner, QueueDep, SessionDep, SettingsDep, Viewer
from app.api.problems import READ_ERRORS, WRITE_ERRORS
from app.models import Campaign
from app.models.status import PlanStatus
from app.schemas.campaign import (
    CampaignCreate,
    CampaignDetail,
    CampaignPlanCreate,
    CampaignPublic,
    CampaignsPublic,
)
from app.schemas.plan import PlanAccepted
from app.services import campaigns as service

router = APIRouter(prefix="/campaigns", tags=["campaigns"])


def _public(session: Session, campaign: Campaign) -> CampaignPublic:
    return CampaignPublic.model_validate(
        {
            **{k: getattr(campaign, k) for k in CampaignPublic.model_fields if k != "schedule_id"},
            "schedule_id": service.schedule_of(session, campaign.id),
        }
    )


@router.post("", response_model=CampaignDetail, status_code=status.HTTP_201_CREATED, responses=WRITE_ERRORS)
def create_campaign(
    request: Request,
    response: Response,
    session: SessionDep,
    queue: QueueDep,
    settings: SettingsDep,
    _key: Planner,
    body: CampaignCreate,
) -> CampaignDetail:
    """Store the campaign and its nightly schedule, and queue the plan of its first day."""
    campaign, _ = service.create_campaign(session, body, queue, settings.replica_name, settings.hangar_swap_s)
    response.headers["Location"] = str(request.url_for("get_campaign", campaign_id=campaign.id))
    return get_campaign(session, _key, campaign.id)


@router.get("", response_model=CampaignsPublic, responses=READ_ERRORS)
def list_campaigns(
    session: SessionDep, _key: Viewer, page: PageDep, line_id: IdFilter = None
) -> CampaignsPublic:
    rows, count = service.list_campaigns(session, page.offset, page.limit, line_id)
    return CampaignsPublic(data=[_public(session, c) for c in rows], count=count)


@router.get("/{campaign_id}", response_model=CampaignDetail, responses=READ_ERRORS)
def get_campaign(session: SessionDep, _key: Viewer, campaign_id: IdPath) -> CampaignDetail:
    """The campaign and its calendar: per day the window, the sorties planned, what flew, what is due."""
    campaign = service.get_campaign(session, campaign_id)
    today = datetime.now(UTC)
    days = service.calendar(session, campaign, today.astimezone(ZoneInfo(campaign.time_zone)).date())
    return CampaignDetail(**_public(session, campaign).model_dump(), calendar=days)


@router.post("/{campaign_id}/plans", response_model=PlanAccepted | None, status_code=status.HTTP_202_ACCEPTED,
             responses=WRITE_ERRORS)  # fmt: skip
def plan_campaign_day(
    request: Request,
    session: SessionDep,
    queue: QueueDep,
    settings: SettingsDep,
    _key: Planner,
    campaign_id: IdPath,
    body: CampaignPlanCreate,
) -> PlanAccepted | None:
    """Plan the campaign from a day (default: the next whose window has not opened) with what was flown
    so far; null when no tower is due that day."""
    campaign = service.get_campaign(session, campaign_id)
    day = body.day or service.next_day(campaign, datetime.now(UTC))
    plan = service.plan_day(session, campaign, day, queue, settings.replica_name, settings.hangar_swap_s)
    if plan is None:
        return None
    url = str(request.url_for("get_plan", plan_id=plan.id))
    return PlanAccepted(id=plan.id, status=PlanStatus.QUEUED, url=url, warnings=[])


@router.delete("/{campaign_id}", status_code=status.HTTP_204_NO_CONTENT, responses=WRITE_ERRORS)
def delete_campaign(session: SessionDep, _key: Planner, campaign_id: IdPath) -> None:
    service.delete_campaign(session, campaign_id)
