"""siting_runs: a line's hangar siting as a job (its request, the planner input, status and layouts),
so that comparing layouts never runs inside a request

Revision ID: 0011
Revises: 0010
Create Date: 2026-12-18 11:01:25
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0011'
down_revision: str | None = '0010'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table('siting_runs',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('line_id', sa.Integer(), nullable=False),
    sa.Column('request', sa.JSON(), nullable=False),
    sa.Column('spec', sa.JSON(), nullable=False),
    sa.Column('status', sa.String(length=20), nullable=False),
    sa.Column('status_reason', sa.Text(), nullable=True),
    sa.Column('replica', sa.String(length=200), nullable=False),
    sa.Column('layouts', sa.JSON(), nullable=True),
    sa.Column('chosen', sa.Integer(), nullable=True),
    sa.Column('created_hangar_ids', sa.JSON(), nullable=True),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('started_at', sa.DateTime(timezone=True), nullable=True),
    sa.Column('finished_at', sa.DateTime(timezone=True), nullable=True),
    sa.ForeignKeyConstraint(['line_id'], ['lines.id'], name=op.f('fk_siting_runs_line_id_lines'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_siting_runs'))
    )
    with op.batch_alter_table('siting_runs', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_siting_runs_line_id'), ['line_id'], unique=False)
        batch_op.create_index(batch_op.f('ix_siting_runs_status'), ['status'], unique=False)



def downgrade() -> None:
    with op.batch_alter_table('siting_runs', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_siting_runs_status'))
        batch_op.drop_index(batch_op.f('ix_siting_runs_line_id'))

    op.drop_table('siting_runs')
