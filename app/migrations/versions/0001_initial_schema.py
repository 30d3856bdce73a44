"""initial schema

Revision ID: 0001
Revises: 
Create Date: 2026-12-14 21:07:26.792194
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op


revision: str = '0001'
down_revision: str | None = None
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table('api_keys',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('name', sa.String(length=200), nullable=False),
    sa.Column('role', sa.String(length=20), nullable=False),
    sa.Column('prefix', sa.String(length=20), nullable=False),
    sa.Column('key_hash', sa.String(length=64), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('revoked_at', sa.DateTime(timezone=True), nullable=True),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_api_keys')),
    sa.UniqueConstraint('key_hash', name=op.f('uq_api_keys_key_hash'))
    )
    op.create_table('lines',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('name', sa.String(length=200), nullable=False),
    sa.Column('voltage_kv', sa.Float(), nullable=True),
    sa.Column('source', sa.String(length=500), nullable=True),
    sa.Column('attribution', sa.String(length=500), nullable=True),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_lines')),
    sa.UniqueConstraint('name', name=op.f('uq_lines_name'))
    )
    op.create_table('risk_models',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('version', sa.String(length=100), nullable=False),
    sa.Column('parameters', sa.JSON(), nullable=False),
    sa.Column('metrics', sa.JSON(), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_risk_models')),
    sa.UniqueConstraint('version', name=op.f('uq_risk_models_version'))
    )
    op.create_table('uav_profiles',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('name', sa.String(length=200), nullable=False),
    sa.Column('cruise_speed_mps', sa.Float(), nullable=False),
    sa.Column('endurance_s', sa.Float(), nullable=False),
    sa.Column('reserve_fraction', sa.Float(), nullable=False),
    sa.Column('takeoff_s', sa.Float(), nullable=False),
    sa.Column('landing_s', sa.Float(), nullable=False),
    sa.Column('max_towers_per_sortie', sa.Integer(), nullable=True),
    sa.Column('inspect_s', sa.Float(), nullable=False),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_uav_profiles')),
    sa.UniqueConstraint('name', name=op.f('uq_uav_profiles_name'))
    )
    op.create_table('audit_log',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('time', sa.DateTime(timezone=True), nullable=False),
    sa.Column('api_key_id', sa.Integer(), nullable=True),
    sa.Column('actor', sa.String(length=200), nullable=False),
    sa.Column('method', sa.String(length=10), nullable=False),
    sa.Column('path', sa.String(length=500), nullable=False),
    sa.Column('status_code', sa.Integer(), nullable=False),
    sa.ForeignKeyConstraint(['api_key_id'], ['api_keys.id'], name=op.f('fk_audit_log_api_key_id_api_keys'), ondelete='SET NULL'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_audit_log'))
    )
    with op.batch_alter_table('audit_log', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_audit_log_time'), ['time'], unique=False)

    op.create_table('hangars',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('name', sa.String(length=200), nullable=False),
    sa.Column('line_id', sa.Integer(), nullable=True),
    sa.Column('lat', sa.Float(), nullable=False),
    sa.Column('lon', sa.Float(), nullable=False),
    sa.Column('elevation_m', sa.Float(), nullable=False),
    sa.Column('battery_sets', sa.Integer(), nullable=False),
    sa.Column('status', sa.String(length=20), nullable=False),
    sa.ForeignKeyConstraint(['line_id'], ['lines.id'], name=op.f('fk_hangars_line_id_lines'), ondelete='SET NULL'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_hangars')),
    sa.UniqueConstraint('name', name=op.f('uq_hangars_name'))
    )
    with op.batch_alter_table('hangars', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_hangars_line_id'), ['line_id'], unique=False)

    op.create_table('towers',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('line_id', sa.Integer(), nullable=False),
    sa.Column('number', sa.Integer(), nullable=False),
    sa.Column('name', sa.String(length=200), nullable=False),
    sa.Column('external_id', sa.String(length=100), nullable=True),
    sa.Column('lat', sa.Float(), nullable=False),
    sa.Column('lon', sa.Float(), nullable=False),
    sa.Column('ground_elevation_m', sa.Float(), nullable=False),
    sa.Column('height_m', sa.Float(), nullable=False),
    sa.Column('inspect_s', sa.Float(), nullable=True),
    sa.ForeignKeyConstraint(['line_id'], ['lines.id'], name=op.f('fk_towers_line_id_lines'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_towers')),
    sa.UniqueConstraint('line_id', 'number', name=op.f('uq_towers_line_id_number'))
    )
    with op.batch_alter_table('towers', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_towers_line_id'), ['line_id'], unique=False)

    op.create_table('plans',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('line_id', sa.Integer(), nullable=False),
    sa.Column('uav_profile_id', sa.Integer(), nullable=False),
    sa.Column('start_hangar_id', sa.Integer(), nullable=False),
    sa.Column('alpha', sa.Float(), nullable=False),
    sa.Column('beta', sa.Float(), nullable=False),
    sa.Column('risk_term', sa.String(length=20), nullable=False),
    sa.Column('solver', sa.String(length=50), nullable=False),
    sa.Column('time_limit_s', sa.Float(), nullable=False),
    sa.Column('max_iterations', sa.Integer(), nullable=True),
    sa.Column('seed', sa.Integer(), nullable=False),
    sa.Column('instance', sa.JSON(), nullable=False),
    sa.Column('status', sa.String(length=20), nullable=False),
    sa.Column('status_reason', sa.Text(), nullable=True),
    sa.Column('progress', sa.Float(), nullable=False),
    sa.Column('best_objective', sa.Float(), nullable=True),
    sa.Column('cancel_requested', sa.Boolean(), nullable=False),
    sa.Column('runner', sa.String(length=200), nullable=False),
    sa.Column('result', sa.JSON(), nullable=True),
    sa.Column('metrics', sa.JSON(), nullable=True),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('started_at', sa.DateTime(timezone=True), nullable=True),
    sa.Column('finished_at', sa.DateTime(timezone=True), nullable=True),
    sa.ForeignKeyConstraint(['line_id'], ['lines.id'], name=op.f('fk_plans_line_id_lines'), ondelete='CASCADE'),
    sa.ForeignKeyConstraint(['start_hangar_id'], ['hangars.id'], name=op.f('fk_plans_start_hangar_id_hangars'), ondelete='RESTRICT'),
    sa.ForeignKeyConstraint(['uav_profile_id'], ['uav_profiles.id'], name=op.f('fk_plans_uav_profile_id_uav_profiles'), ondelete='RESTRICT'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_plans'))
    )
    with op.batch_alter_table('plans', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_plans_line_id'), ['line_id'], unique=False)
        batch_op.create_index(batch_op.f('ix_plans_status'), ['status'], unique=False)

    op.create_table('risk_assessments',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('tower_id', sa.Integer(), nullable=False),
    sa.Column('p_high', sa.Float(), nullable=False),
    sa.Column('model_version', sa.String(length=100), nullable=False),
    sa.Column('assessed_at', sa.DateTime(timezone=True), nullable=False),
    sa.ForeignKeyConstraint(['tower_id'], ['towers.id'], name=op.f('fk_risk_assessments_tower_id_towers'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_risk_assessments'))
    )
    with op.batch_alter_table('risk_assessments', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_risk_assessments_assessed_at'), ['assessed_at'], unique=False)
        batch_op.create_index(batch_op.f('ix_risk_assessments_tower_id'), ['tower_id'], unique=False)

    op.create_table('risk_records',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('tower_id', sa.Integer(), nullable=False),
    sa.Column('observed_on', sa.Date(), nullable=False),
    sa.Column('abnormal_freq_per_year', sa.Float(), nullable=True),
    sa.Column('slope_deg', sa.Float(), nullable=True),
    sa.Column('residential_km', sa.Float(), nullable=True),
    sa.Column('river_km', sa.Float(), nullable=True),
    sa.Column('footing_tilt_permille', sa.Float(), nullable=True),
    sa.Column('hazard_level', sa.String(length=4), nullable=True),
    sa.Column('state', sa.String(length=10), nullable=True),
    sa.ForeignKeyConstraint(['tower_id'], ['towers.id'], name=op.f('fk_risk_records_tower_id_towers'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_risk_records'))
    )
    with op.batch_alter_table('risk_records', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_risk_records_tower_id'), ['tower_id'], unique=False)

    op.create_table('schedules',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('line_id', sa.Integer(), nullable=False),
    sa.Column('uav_profile_id', sa.Integer(), nullable=False),
    sa.Column('start_hangar_id', sa.Integer(), nullable=True),
    sa.Column('cron', sa.String(length=100), nullable=False),
    sa.Column('alpha', sa.Float(), nullable=False),
    sa.Column('beta', sa.Float(), nullable=False),
    sa.Column('risk_term', sa.String(length=20), nullable=False),
    sa.Column('solver', sa.String(length=50), nullable=False),
    sa.Column('time_limit_s', sa.Float(), nullable=False),
    sa.Column('enabled', sa.Boolean(), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.ForeignKeyConstraint(['line_id'], ['lines.id'], name=op.f('fk_schedules_line_id_lines'), ondelete='CASCADE'),
    sa.ForeignKeyConstraint(['start_hangar_id'], ['hangars.id'], name=op.f('fk_schedules_start_hangar_id_hangars'), ondelete='SET NULL'),
    sa.ForeignKeyConstraint(['uav_profile_id'], ['uav_profiles.id'], name=op.f('fk_schedules_uav_profile_id_uav_profiles'), ondelete='RESTRICT'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_schedules'))
    )
    with op.batch_alter_table('schedules', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_schedules_line_id'), ['line_id'], unique=False)

    op.create_table('vehicles',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('name', sa.String(length=200), nullable=False),
    sa.Column('connection_url', sa.String(length=500), nullable=False),
    sa.Column('uav_profile_id', sa.Integer(), nullable=False),
    sa.Column('home_hangar_id', sa.Integer(), nullable=True),
    sa.ForeignKeyConstraint(['home_hangar_id'], ['hangars.id'], name=op.f('fk_vehicles_home_hangar_id_hangars'), ondelete='SET NULL'),
    sa.ForeignKeyConstraint(['uav_profile_id'], ['uav_profiles.id'], name=op.f('fk_vehicles_uav_profile_id_uav_profiles'), ondelete='RESTRICT'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_vehicles')),
    sa.UniqueConstraint('name', name=op.f('uq_vehicles_name'))
    )
    with op.batch_alter_table('vehicles', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_vehicles_home_hangar_id'), ['home_hangar_id'], unique=False)
        batch_op.create_index(batch_op.f('ix_vehicles_uav_profile_id'), ['uav_profile_id'], unique=False)

    op.create_table('dispatches',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('plan_id', sa.Integer(), nullable=False),
    sa.Column('vehicle_id', sa.Integer(), nullable=False),
    sa.Column('status', sa.String(length=20), nullable=False),
    sa.Column('state', sa.JSON(), nullable=True),
    sa.Column('error', sa.Text(), nullable=True),
    sa.Column('runner', sa.String(length=200), nullable=False),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.Column('updated_at', sa.DateTime(timezone=True), nullable=False),
    sa.ForeignKeyConstraint(['plan_id'], ['plans.id'], name=op.f('fk_dispatches_plan_id_plans'), ondelete='RESTRICT'),
    sa.ForeignKeyConstraint(['vehicle_id'], ['vehicles.id'], name=op.f('fk_dispatches_vehicle_id_vehicles'), ondelete='RESTRICT'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_dispatches'))
    )
    with op.batch_alter_table('dispatches', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_dispatches_plan_id'), ['plan_id'], unique=False)
        batch_op.create_index(batch_op.f('ix_dispatches_status'), ['status'], unique=False)
        batch_op.create_index(batch_op.f('ix_dispatches_vehicle_id'), ['vehicle_id'], unique=False)

    op.create_table('schedule_runs',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('schedule_id', sa.Integer(), nullable=False),
    sa.Column('slot_time', sa.DateTime(timezone=True), nullable=False),
    sa.Column('replica', sa.String(length=200), nullable=False),
    sa.Column('plan_id', sa.Integer(), nullable=True),
    sa.Column('error', sa.String(length=2000), nullable=True),
    sa.Column('created_at', sa.DateTime(timezone=True), nullable=False),
    sa.ForeignKeyConstraint(['plan_id'], ['plans.id'], name=op.f('fk_schedule_runs_plan_id_plans'), ondelete='SET NULL'),
    sa.ForeignKeyConstraint(['schedule_id'], ['schedules.id'], name=op.f('fk_schedule_runs_schedule_id_schedules'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_schedule_runs')),
    sa.UniqueConstraint('schedule_id', 'slot_time', name=op.f('uq_schedule_runs_schedule_id_slot_time'))
    )
    with op.batch_alter_table('schedule_runs', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_schedule_runs_schedule_id'), ['schedule_id'], unique=False)

    op.create_table('sorties',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('plan_id', sa.Integer(), nullable=False),
    sa.Column('seq', sa.Integer(), nullable=False),
    sa.Column('from_hangar', sa.String(length=200), nullable=False),
    sa.Column('to_hangar', sa.String(length=200), nullable=False),
    sa.Column('towers', sa.JSON(), nullable=False),
    sa.Column('distance_m', sa.Float(), nullable=False),
    sa.Column('energy_s', sa.Float(), nullable=False),
    sa.Column('reserve_left_s', sa.Float(), nullable=False),
    sa.ForeignKeyConstraint(['plan_id'], ['plans.id'], name=op.f('fk_sorties_plan_id_plans'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_sorties'))
    )
    with op.batch_alter_table('sorties', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_sorties_plan_id'), ['plan_id'], unique=False)

    op.create_table('dispatch_events',
    sa.Column('id', sa.Integer(), nullable=False),
    sa.Column('dispatch_id', sa.Integer(), nullable=False),
    sa.Column('time', sa.DateTime(timezone=True), nullable=False),
    sa.Column('kind', sa.String(length=50), nullable=False),
    sa.Column('sortie', sa.Integer(), nullable=True),
    sa.Column('detail', sa.JSON(), nullable=False),
    sa.ForeignKeyConstraint(['dispatch_id'], ['dispatches.id'], name=op.f('fk_dispatch_events_dispatch_id_dispatches'), ondelete='CASCADE'),
    sa.PrimaryKeyConstraint('id', name=op.f('pk_dispatch_events'))
    )
    with op.batch_alter_table('dispatch_events', schema=None) as batch_op:
        batch_op.create_index(batch_op.f('ix_dispatch_events_dispatch_id'), ['dispatch_id'], unique=False)



def downgrade() -> None:
    with op.batch_alter_table('dispatch_events', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_dispatch_events_dispatch_id'))

    op.drop_table('dispatch_events')
    with op.batch_alter_table('sorties', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_sorties_plan_id'))

    op.drop_table('sorties')
    with op.batch_alter_table('schedule_runs', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_schedule_runs_schedule_id'))

    op.drop_table('schedule_runs')
    with op.batch_alter_table('dispatches', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_dispatches_vehicle_id'))
        batch_op.drop_index(batch_op.f('ix_dispatches_status'))
        batch_op.drop_index(batch_op.f('ix_dispatches_plan_id'))

    op.drop_table('dispatches')
    with op.batch_alter_table('vehicles', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_vehicles_uav_profile_id'))
        batch_op.drop_index(batch_op.f('ix_vehicles_home_hangar_id'))

    op.drop_table('vehicles')
    with op.batch_alter_table('schedules', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_schedules_line_id'))

    op.drop_table('schedules')
    with op.batch_alter_table('risk_records', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_risk_records_tower_id'))

    op.drop_table('risk_records')
    with op.batch_alter_table('risk_assessments', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_risk_assessments_tower_id'))
        batch_op.drop_index(batch_op.f('ix_risk_assessments_assessed_at'))

    op.drop_table('risk_assessments')
    with op.batch_alter_table('plans', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_plans_status'))
        batch_op.drop_index(batch_op.f('ix_plans_line_id'))

    op.drop_table('plans')
    with op.batch_alter_table('towers', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_towers_line_id'))

    op.drop_table('towers')
    with op.batch_alter_table('hangars', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_hangars_line_id'))

    op.drop_table('hangars')
    with op.batch_alter_table('audit_log', schema=None) as batch_op:
        batch_op.drop_index(batch_op.f('ix_audit_log_time'))

    op.drop_table('audit_log')
    op.drop_table('uav_profiles')
    op.drop_table('risk_models')
    op.drop_table('lines')
    op.drop_table('api_keys')
