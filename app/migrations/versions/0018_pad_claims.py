"""pad_claims: the landing pad each vehicle holds (where it stands, and where it was cleared to land),
UNIQUE per hangar and slot; every vehicle standing in a hangar holds a pad there

Revision ID: 0018
Revises: 0017
Create Date: 2026-12-18 19:00:00
"""

from collections import defaultdict
from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0018"
down_revision: str | None = "0017"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    claims = op.create_table(
        "pad_claims",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("hangar_id", sa.Integer(), nullable=False),
        sa.Column("slot", sa.Integer(), nullable=False),
        sa.Column("vehicle_id", sa.Integer(), nullable=False),
        sa.Column("bound", sa.Boolean(), nullable=False),
        sa.Column("claimed_at", sa.DateTime(timezone=True), nullable=False),
        sa.ForeignKeyConstraint(
            ["hangar_id"], ["hangars.id"], name=op.f("fk_pad_claims_hangar_id_hangars"), ondelete="CASCADE"
        ),
        sa.ForeignKeyConstraint(
            ["vehicle_id"],
            ["vehicles.id"],
            name=op.f("fk_pad_claims_vehicle_id_vehicles"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_pad_claims")),
        sa.UniqueConstraint("hangar_id", "slot", name=op.f("uq_pad_claims_hangar_id_slot")),
    )
    with op.batch_alter_table("pad_claims", schema=None) as batch_op:
        batch_op.create_index(batch_op.f("ix_pad_claims_hangar_id"), ["hangar_id"], unique=False)
        batch_op.create_index(batch_op.f("ix_pad_claims_vehicle_id"), ["vehicle_id"], unique=False)
    standing = op.get_bind().execute(
        sa.text(
            "SELECT id, hangar_id FROM vehicles WHERE hangar_id IS NOT NULL AND state != 'flying' ORDER BY id"
        )
    )
    slots: dict[int, int] = defaultdict(int)
    rows = []
    for vehicle_id, hangar_id in standing:
        rows.append(
            {"hangar_id": hangar_id, "slot": slots[hangar_id], "vehicle_id": vehicle_id, "bound": False}
            | {"claimed_at": sa.func.now()}
        )
        slots[hangar_id] += 1
    for row in rows:
        op.get_bind().execute(claims.insert().values(**row))


def downgrade() -> None:
    with op.batch_alter_table("pad_claims", schema=None) as batch_op:
        batch_op.drop_index(batch_op.f("ix_pad_claims_vehicle_id"))
        batch_op.drop_index(batch_op.f("ix_pad_claims_hangar_id"))
    op.drop_table("pad_claims")
