"""Pure optimisation and models for tower inspection from hangars: no database, HTTP, MAVLink or file I/O
inside the core. Entry points: `read_instance` / `parse_instance`, `evaluate`, `solve`."""

from planner.evaluate import Evaluation, RouteError, Sortie, evaluate, parse_route
from planner.model import UAV, Instance
from planner.objective import Scale, Weights
from planner.schema import InstanceError, instance_to_dict, parse_instance, read_instance

__all__ = [
    "UAV",
    "Evaluation",
    "Instance",
    "InstanceError",
    "RouteError",
    "Scale",
    "Sortie",
    "Weights",
    "evaluate",
    "instance_to_dict",
    "parse_instance",
    "parse_route",
    "read_instance",
]
