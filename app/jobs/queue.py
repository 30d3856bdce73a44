"""The one interface routes and services use to run planning, siting and training jobs.

An implementation runs jobs on this machine (`LocalJobQueue`, in planning processes) or hands them to
the job engine (Procrastinate, on the same PostgreSQL); the job itself is `app.jobs.planning.run_plan`."""

from __future__ import annotations

from typing import Protocol


class JobQueue(Protocol):
    def submit(self, plan_id: int) -> None:
        """Run the planning job of a stored, queued plan."""

    def site(self, siting_id: int) -> None:
        """Run the siting job of a stored, queued siting run."""

    def train(self, training_id: int) -> None:
        """Run the training job of a stored, queued training run."""

    def cancel(self, plan_id: int) -> None:
        """Ask a running job to stop (the plan row's `cancel_requested` flag is the durable request)."""

    def recover_on_start(self) -> list[int]:
        """Settle plans a previous run of this replica left behind, and from then on those whose job a
        database outage cut short; returns the ids re-queued now."""

    def shutdown(self) -> None:
        """Stop taking jobs and let running ones stop."""
