"""A plan's result stored once: plans.metrics and the sorties table go (both are read from plans.result);
the count of unassessed towers gets its column, the dispatch whose leftover towers a plan plans moves
into plans.request; plans.mission holds the flyable plan its job builds once (null for the plans made
before: they are planned again to be flown)

Revision ID: 0015
Revises: 0014
Create Date: 2026-12-18 14:30:00
"""

from collections.abc import Sequence
from typing import Any

import sqlalchemy as sa
from alembic import op

revision: str = "0015"
down_revision: str | None = "0014"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

_FIGURES = ("distance_m", "risk_ratio_sum", "risk_latency", "objective", "feasible", "proven_infeasible")
_MORE = ("lower_bound_m", "gap", "runtime_s", "search_s")


def _plans(*columns: str) -> sa.TableClause:
    types: dict[str, Any] = {"unassessed_towers": sa.Integer(), "status": sa.String(20)}
    return sa.table("plans", sa.column("id", sa.Integer()), *(sa.column(c, types.get(c, sa.JSON())) for c in columns))


def upgrade() -> None:
    with op.batch_alter_table("plans", schema=None) as batch_op:
        batch_op.add_column(sa.Column("unassessed_towers", sa.Integer(), nullable=True))
        batch_op.add_column(sa.Column("mission", sa.JSON(), nullable=True))
    bind = op.get_bind()
    plans = _plans("metrics", "request", "unassessed_towers")
    for plan_id, metrics, request in bind.execute(sa.select(plans.c.id, plans.c.metrics, plans.c.request)).all():
        metrics = metrics or {}
        request = {**(request or {}), "after_dispatch_id": metrics.get("after_dispatch_id")}
        bind.execute(
            plans.update()
            .where(plans.c.id == plan_id)
            .values(request=request, unassessed_towers=metrics.get("unassessed_towers"))
        )
    with op.batch_alter_table("sorties", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_sorties_plan_id"))
    op.drop_table("sorties")
    with op.batch_alter_table("plans", schema=None) as batch_op:
        batch_op.drop_column("metrics")


def downgrade() -> None:
    with op.batch_alter_table("plans", schema=None) as batch_op:
        batch_op.add_column(sa.Column("metrics", sa.JSON(), nullable=True))
    sorties = op.create_table(
        "sorties",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("plan_id", sa.Integer(), nullable=False),
        sa.Column("seq", sa.Integer(), nullable=False),
        sa.Column("from_hangar", sa.String(length=200), nullable=False),
        sa.Column("to_hangar", sa.String(length=200), nullable=False),
        sa.Column("towers", sa.JSON(), nullable=False),
        sa.Column("distance_m", sa.Float(), nullable=False),
        sa.Column("energy_s", sa.Float(), nullable=False),
        sa.Column("reserve_left_s", sa.Float(), nullable=False),
        sa.ForeignKeyConstraint(
            ["plan_id"], ["plans.id"], name=op.f("fk_sorties_plan_id_plans"), ondelete="CASCADE"
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_sorties")),
    )
    with op.batch_alter_table("sorties", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_sorties_plan_id"), ["plan_id"], unique=False)
    bind = op.get_bind()
    plans = _plans("metrics", "request", "result", "unassessed_towers", "status")
    rows = bind.execute(
        sa.select(plans.c.id, plans.c.request, plans.c.result, plans.c.unassessed_towers, plans.c.status)
    ).all()
    for plan_id, request, result, unassessed, status in rows:
        request = dict(request or {})
        after = request.pop("after_dispatch_id", None)
        metrics: dict[str, Any] = {} if after is None else {"after_dispatch_id": after}
        if unassessed is not None:
            metrics["unassessed_towers"] = unassessed
        if result:
            metrics.update({k: result.get(k) for k in (*_FIGURES, *_MORE)})
            metrics["sorties"] = len(result.get("sorties", []))
        bind.execute(plans.update().where(plans.c.id == plan_id).values(metrics=metrics, request=request))
        planned = result.get("sorties", []) if result and status == "done" else []
        if planned:
            bind.execute(
                sorties.insert(),
                [
                    {
                        "plan_id": plan_id,
                        "seq": k,
                        "from_hangar": s["from"],
                        "to_hangar": s["to"],
                        "towers": s["towers"],
                        "distance_m": s["distance_m"],
                        "energy_s": s["energy_s"],
                        "reserve_left_s": s["reserve_left_s"],
                    }
                    for k, s in enumerate(planned, start=1)
                ],
            )
    with op.batch_alter_table("plans", schema=None) as batch_op:
        batch_op.drop_column("mission")
        batch_op.drop_column("unassessed_towers")
