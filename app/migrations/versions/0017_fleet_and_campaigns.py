"""fleet plans and campaigns: hangars' pads and pack recharge time, a plan's fleet plan and campaign day,
campaigns, and a schedule's campaign

Revision ID: 0017
Revises: 0016
Create Date: 2026-12-18 18:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0017"
down_revision: str | None = "0016"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "campaigns",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("line_id", sa.Integer(), nullable=False),
        sa.Column("uav_profile_id", sa.Integer(), nullable=False),
        sa.Column("vehicle_ids", sa.JSON(), nullable=False),
        sa.Column("time_zone", sa.String(length=64), nullable=False),
        sa.Column("window_start", sa.String(length=5), nullable=False),
        sa.Column("window_end", sa.String(length=5), nullable=False),
        sa.Column("start_date", sa.Date(), nullable=False),
        sa.Column("days", sa.Integer(), nullable=False),
        sa.Column("revisit", sa.JSON(), nullable=False),
        sa.Column("sorties_per_day", sa.Integer(), nullable=True),
        sa.Column("alpha", sa.Float(), nullable=False),
        sa.Column("beta", sa.Float(), nullable=False),
        sa.Column("risk_term", sa.String(length=20), nullable=False),
        sa.Column("time_limit_s", sa.Float(), nullable=False),
        sa.Column("max_iterations", sa.Integer(), nullable=True),
        sa.Column("enabled", sa.Boolean(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(
            ["line_id"], ["lines.id"], name=op.f("fk_campaigns_line_id_lines"), ondelete="CASCADE"
        ),
        sa.ForeignKeyConstraint(
            ["uav_profile_id"],
            ["uav_profiles.id"],
            name=op.f("fk_campaigns_uav_profile_id_uav_profiles"),
            ondelete="RESTRICT",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_campaigns")),
        sa.UniqueConstraint("name", name=op.f("uq_campaigns_name")),
    )
    with op.batch_alter_table("campaigns", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_campaigns_line_id"), ["line_id"], unique=False)
    with op.batch_alter_table("hangars", schema=None) as batch_op:
        batch_op.add_column(sa.Column("recharge_s", sa.Float(), nullable=True))
        batch_op.add_column(sa.Column("pads", sa.Integer(), server_default="1", nullable=False))
    with op.batch_alter_table("plans", schema=None) as batch_op:
        batch_op.add_column(sa.Column("fleet_plan_id", sa.Integer(), nullable=True))
        batch_op.add_column(sa.Column("campaign_id", sa.Integer(), nullable=True))
        batch_op.add_column(sa.Column("campaign_day", sa.Date(), nullable=True))
        batch_op.create_index(batch_op.f("ix_plans_fleet_plan_id"), ["fleet_plan_id"], unique=False)
        batch_op.create_index(batch_op.f("ix_plans_campaign_id"), ["campaign_id"], unique=False)
        batch_op.create_foreign_key(
            batch_op.f("fk_plans_fleet_plan_id_plans"), "plans", ["fleet_plan_id"], ["id"], ondelete="CASCADE"
        )
        batch_op.create_foreign_key(
            batch_op.f("fk_plans_campaign_id_campaigns"),
            "campaigns",
            ["campaign_id"],
            ["id"],
            ondelete="SET NULL",
        )
    with op.batch_alter_table("schedules", schema=None) as batch_op:
        batch_op.add_column(sa.Column("campaign_id", sa.Integer(), nullable=True))
        batch_op.create_index(batch_op.f("ix_schedules_campaign_id"), ["campaign_id"], unique=False)
        batch_op.create_foreign_key(
            batch_op.f("fk_schedules_campaign_id_campaigns"),
            "campaigns",
            ["campaign_id"],
            ["id"],
            ondelete="CASCADE",
        )


def downgrade() -> None:
    with op.batch_alter_table("schedules", schema=None) as batch_op:
        batch_op.drop_constraint(batch_op.f("fk_schedules_campaign_id_campaigns"), type_="foreignkey")
        batch_op.drop_index(batch_op.f("ix_schedules_campaign_id"))
        batch_op.drop_column("campaign_id")
    with op.batch_alter_table("plans", schema=None) as batch_op:
        batch_op.drop_constraint(batch_op.f("fk_plans_campaign_id_campaigns"), type_="foreignkey")
        batch_op.drop_constraint(batch_op.f("fk_plans_fleet_plan_id_plans"), type_="foreignkey")
        batch_op.drop_index(batch_op.f("ix_plans_campaign_id"))
        batch_op.drop_index(batch_op.f("ix_plans_fleet_plan_id"))
        batch_op.drop_column("campaign_day")
        batch_op.drop_column("campaign_id")
        batch_op.drop_column("fleet_plan_id")
    with op.batch_alter_table("hangars", schema=None) as batch_op:
        batch_op.drop_column("pads")
        batch_op.drop_column("recharge_s")
    with op.batch_alter_table("campaigns", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_campaigns_line_id"))
    op.drop_table("campaigns")
