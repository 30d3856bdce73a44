"""/risk-records, /risk-assessments, /risk-models, /risk-trainings: the decision table, tower scores,
trained models and the runs that train them (a job, as a plan is). The decision table is recorded line
data, kept by dispatchers; planners train models and score towers."""

from __future__ import annotations

from dataclasses import asdict
from typing import Annotated, Literal

from fastapi import APIRouter, File, Request, Response, UploadFile, status

from app.api.deps import (
    Dispatcher,
    IdFilter,
    IdPath,
    PageDep,
    Planner,
    QueueDep,
    SessionDep,
    SettingsDep,
    Viewer,
)
from app.api.filters import VersionFilter
from app.api.problems import READ_ERRORS, WRITE_ERRORS
from app.models.status import RunStatus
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
    TrainingAccepted,
    TrainingPublic,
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


@router.post(
    "/risk-models",
    response_model=TrainingAccepted,
    status_code=status.HTTP_202_ACCEPTED,
    responses=WRITE_ERRORS,
)
def train_model(
    request: Request,
    response: Response,
    session: SessionDep,
    queue: QueueDep,
    settings: SettingsDep,
    _key: Planner,
    body: TrainRequest,
) -> TrainingAccepted:
    """Queue the training of the naive Bayes model on the decision table (of one line, or all) with
    cross-validated metrics: poll the run (`Location`, `/risk-trainings/{id}`) for its `model_id`. An
    unknown line or bad settings are 422 here; records that cannot train a model (too few, one state only,
    fewer of a state than `folds`) are found by the job, and the run fails saying why. The same data and
    settings give the same version: the run is done with the model stored before and `created` false."""
    run = risk_service.create_training(session, body, queue, settings.replica_name)
    url = str(request.url_for("get_training", training_id=run.id))
    response.headers["Location"] = url
    return TrainingAccepted(id=run.id, status=RunStatus.QUEUED, url=url)


@router.get("/risk-trainings/{training_id}", response_model=TrainingPublic, responses=READ_ERRORS)
def get_training(session: SessionDep, _key: Viewer, training_id: IdPath) -> TrainingPublic:
    """The training run's status; once done, the model (`GET /risk-models/{model_id}`) and whether this
    run stored it (`created`), or once failed, why (`status_reason`)."""
    return TrainingPublic.model_validate(risk_service.get_training(session, training_id))


@router.post(
    "/lines/{line_id}/risk-assessments", response_model=AssessmentRun, status_code=201, responses=WRITE_ERRORS
)
def assess_line(session: SessionDep, _key: Planner, line_id: IdPath, body: AssessRequest) -> AssessmentRun:
    """Score each tower of the line from its latest record with a stored model (default: the newest);
    plans then take these scores as risk."""
    done = risk_service.assess_line(session, line_id, body.model_id)
    return AssessmentRun(line_id=line_id, **asdict(done))
