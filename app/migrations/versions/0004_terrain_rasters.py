"""terrain_rasters (DEMs stored per line), and where each tower's and hangar's elevation came from

towers.ground_elevation_source and hangars.elevation_source: "import", "manual", "dem", "interpolated" or
NULL (app/models/terrain.py). Elevations already stored that are not 0 m were given by someone, so they
are marked as given ("import" for towers, which mostly come from files; "manual" for hangars), and a
terrain import leaves them alone; 0 m is the old default and stays unmarked.

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-18 10:00:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0004"
down_revision: str | None = "0003"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "terrain_rasters",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("line_id", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(length=255), nullable=False),
        sa.Column("data", sa.LargeBinary(), nullable=False),
        sa.Column("size_bytes", sa.Integer(), nullable=False),
        sa.Column("crs", sa.Text(), nullable=False),
        sa.Column("west", sa.Float(), nullable=False),
        sa.Column("south", sa.Float(), nullable=False),
        sa.Column("east", sa.Float(), nullable=False),
        sa.Column("north", sa.Float(), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(
            ["line_id"], ["lines.id"], name=op.f("fk_terrain_rasters_line_id_lines"), ondelete="CASCADE"
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_terrain_rasters")),
        sa.UniqueConstraint("line_id", "name", name=op.f("uq_terrain_rasters_line_id_name")),
    )
    with op.batch_alter_table("terrain_rasters", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_terrain_rasters_line_id"), ["line_id"], unique=False)

    with op.batch_alter_table("towers", schema=None) as batch_op:
        batch_op.add_column(sa.Column("ground_elevation_source", sa.String(length=20), nullable=True))
    with op.batch_alter_table("hangars", schema=None) as batch_op:
        batch_op.add_column(sa.Column("elevation_source", sa.String(length=20), nullable=True))
    op.execute("UPDATE towers SET ground_elevation_source = 'import' WHERE ground_elevation_m <> 0")
    op.execute("UPDATE hangars SET elevation_source = 'manual' WHERE elevation_m <> 0")


def downgrade() -> None:
    with op.batch_alter_table("hangars", schema=None) as batch_op:
        batch_op.drop_column("elevation_source")
    with op.batch_alter_table("towers", schema=None) as batch_op:
        batch_op.drop_column("ground_elevation_source")
    with op.batch_alter_table("terrain_rasters", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_terrain_rasters_line_id"))
    op.drop_table("terrain_rasters")
