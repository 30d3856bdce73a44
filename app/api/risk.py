"""/risk-records, /risk-assessments, /risk-models: the decision table, tower scores and trained models.
The decision table is recorded line data, kept by dispatchers; planners train models and score towers."""

from __future__ import annotations

from dataclasses import asdict
from typing import Annotated, Literal

from fastapi import APIRouter, File, Response, UploadFile, status

from app.api.deps import Dispatcher, IdFilter, IdPath, PageDep, Planner, SessionDep, Viewer
from app.api.filters import VersionFilter
from app.api.problems import READ_ERRORS, WRITE_ERRORS
from app.schemas.risk import (
    AssessmentRun,
    AssessRequest,
    RiskAssessmentPublic,
    RiskAssessmentsPublic,
    RiskImport,
    RiskModelPublic,
    RiskModelsPublic,
    RiskModelSummary,
    RiskRecordCreate,
    RiskRecordPublic,
    RiskRecordsPublic,
    TrainRequest,
)
from app.services import risk as risk_service
from app.services import risk_records as service

router = APIRouter(tags=["risk"])


@router.get("/risk-records", response_model=RiskRecordsPublic, responses=READ_ERRORS)
def list_records(
    session: SessionDep,
    _key: Viewer,
    page: PageDep,
    tower_id: IdFilter = None,
    line_id: IdFilter = None,
    state: Literal["abnormal", "normal"] | None = None,
) -> RiskRecordsPublic:
    rows, count = service.list_records(session, page.offset, page.limit, tower_id, line_id, state)
    return RiskRecordsPublic(data=[RiskRecordPublic.model_validate(r) for r in rows], count=count)


@router.post(
    "/risk-records",
    response_model=RiskRecordPublic,
    status_code=status.HTTP_201_CREATED,
    responses=WRITE_ERRORS,
)
def create_record(session: SessionDep, _key: Dispatcher, body: RiskRecordCreate) -> RiskRecordPublic:
    return RiskRecordPublic.model_validate(service.create_record(session, body))


@router.get("/risk-records/{record_id}", response_model=RiskRecordPublic, responses=READ_ERRORS)
def get_record(session: SessionDep, _key: Viewer, record_id: IdPath) -> RiskRecordPublic:
    return RiskRecordPublic.model_validate(service.get_record(session, record_id))


@router.delete("/risk-records/{record_id}", status_code=status.HTTP_204_NO_CONTENT, responses=WRITE_ERRORS)
def delete_record(session: SessionDep, _key: Dispatcher, record_id: IdPath) -> None:
    service.delete_record(session, record_id)


@router.post(
    "/lines/{line_id}/risk-records/import",
    response_model=RiskImport,
    status_code=status.HTTP_201_CREATED,
    responses=WRITE_ERRORS,
)
def import_records(
    session: SessionDep,
    _key: Dispatcher,
    line_id: IdPath,
    file: Annotated[UploadFile, File(description="CSV: tower (number), observed_on, the six factors, state")],
) -> RiskImport:
    """Add a line's decision table in one transaction; every bad row is named in the answer."""
    return RiskImport(line_id=line_id, imported=service.import_records(session, line_id, file.file.read()))


@router.get("/risk-assessments", response_model=RiskAssessmentsPublic, responses=READ_ERRORS)
def list_assessments(
    session: SessionDep,
    _key: Viewer,
    page: PageDep,
    tower_id: IdFilter = None,
    line_id: IdFilter = None,
    model_version: VersionFilter = None,
) -> RiskAssessmentsPublic:
    """Tower scores (`P_H`), newest first."""
    rows, count = service.list_assessments(session, page.offset, page.limit, tower_id, line_id, model_version)
    return RiskAssessmentsPublic(data=[RiskAssessmentPublic.model_validate(r) for r in rows], count=count)


@router.get("/risk-models", response_model=RiskModelsPublic, responses=READ_ERRORS)
def list_models(session: SessionDep, _key: Viewer, page: PageDep) -> RiskModelsPublic:
    rows, count = service.list_models(session, page.offset, page.limit)
    return RiskModelsPublic(data=[RiskModelSummary.model_validate(r) for r in rows], count=count)


@router.get("/risk-models/{model_id}", response_model=RiskModelPublic, responses=READ_ERRORS)
def get_model(session: SessionDep, _key: Viewer, model_id: IdPath) -> RiskModelPublic:
    return RiskModelPublic.model_validate(service.get_model(session, model_id))


@router.post("/risk-models", response_model=RiskModelPublic, status_code=201, responses=WRITE_ERRORS)
def train_model(
    session: SessionDep, _key: Planner, body: TrainRequest, response: Response
) -> RiskModelPublic:
    """Train the naive Bayes model on the decision table (of one line, or all) with cross-validated
    metrics; the same data and settings give the same version, answered with 200 instead of 201."""
    model, new = risk_service.train_model(session, body)
    if not new:
        response.status_code = 200
    return RiskModelPublic.model_validate(model)


@router.post(
    "/lines/{line_id}/risk-assessments", response_model=AssessmentRun, status_code=201, responses=WRITE_ERRORS
)
def assess_line(session: SessionDep, _key: Planner, line_id: IdPath, body: AssessRequest) -> AssessmentRun:
    """Score each tower of the line from its latest record with a stored model (default: the newest);
    plans then take these scores as risk."""
    done = risk_service.assess_line(session, line_id, body.model_id)
    return AssessmentRun(line_id=line_id, **asdict(done))
