"""A plan's result stored once: its headline figures in columns of their own, the rest in plans.result;
plans.metrics and the sorties table go (both were copies); the count of unassessed towers gets its
column, the dispatch whose leftover towers a plan plans moves into plans.request; plans.mission holds the
flyable plan its job builds once (null for the plans made before: they are planned again to be flown)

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

FLOATS = ("distance_m", "risk_ratio_sum", "risk_latency", "objective", "lower_bound_m", "gap")
FLOATS += ("runtime_s", "search_s")
FLAGS = ("feasible", "proven_infeasible")
FIGURES = FLOATS + FLAGS


def _figure_columns() -> list[sa.Column[Any]]:
    return [
        *(sa.Column(name, sa.Float(), nullable=True) for name in FLOATS),
        *(sa.Column(name, sa.Boolean(), nullable=True) for name in FLAGS),
        sa.Column("sortie_count", sa.Integer(), nullable=True),
    ]


def _plans() -> sa.TableClause:
    return sa.table(
        "plans",
        sa.column("id", sa.Integer()),
        sa.column("status", sa.String(20)),
        sa.column("metrics", sa.JSON()),
        sa.column("request", sa.JSON()),
        sa.column("result", sa.JSON()),
        sa.column("unassessed_towers", sa.Integer()),
        sa.column("sortie_count", sa.Integer()),
        *(sa.column(name, sa.Float()) for name in FLOATS),
        *(sa.column(name, sa.Boolean()) for name in FLAGS),
    )


def upgrade() -> None:
    with op.batch_alter_table("plans", schema=None) as batch_op:
        batch_op.add_column(sa.Column("unassessed_towers", sa.Integer(), nullable=True))
        batch_op.add_column(sa.Column("mission", sa.JSON(), nullable=True))
        for column in _figure_columns():
            batch_op.add_column(column)
    bind = op.get_bind()
    plans = _plans()
    rows = bind.execute(sa.select(plans.c.id, plans.c.metrics, plans.c.request, plans.c.result)).all()
    for plan_id, metrics, request, result in rows:
        metrics = metrics or {}
        values: dict[str, Any] = {
            "request": {**(request or {}), "after_dispatch_id": metrics.get("after_dispatch_id")},
            "unassessed_towers": metrics.get("unassessed_towers"),
        }
        if result is not None:
            rest = dict(result)
            values.update({name: rest.pop(name, None) for name in FIGURES})
            values["sortie_count"] = len(rest.get("sorties", []))
            values["result"] = rest
        bind.execute(plans.update().where(plans.c.id == plan_id).values(**values))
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
    plans = _plans()
    columns = [plans.c.id, plans.c.status, plans.c.request, plans.c.result, plans.c.unassessed_towers]
    rows = bind.execute(sa.select(*columns, *(plans.c[name] for name in FIGURES))).all()
    for plan_id, status, request, result, unassessed, *figures in rows:
        request = dict(request or {})
        after = request.pop("after_dispatch_id", None)
        metrics: dict[str, Any] = {} if after is None else {"after_dispatch_id": after}
        if unassessed is not None:
            metrics["unassessed_towers"] = unassessed
        values: dict[str, Any] = {"request": request}
        if result is not None:
            result = {**result, **dict(zip(FIGURES, figures, strict=True))}
            metrics.update({name: result.get(name) for name in FIGURES})
            metrics["sorties"] = len(result.get("sorties", []))
            values["result"] = result
        bind.execute(plans.update().where(plans.c.id == plan_id).values(metrics=metrics, **values))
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
        for column in reversed(_figure_columns()):
            batch_op.drop_column(column.name)
        batch_op.drop_column("mission")
        batch_op.drop_column("unassessed_towers")
