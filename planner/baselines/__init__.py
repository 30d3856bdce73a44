"""The paper's algorithms as baselines for our solver: plain and improved ant colony, a genetic algorithm
and a particle swarm, each searching tower orders and decoding them into routes either the paper's way
("aco", ...) or through our optimal split ("aco+split", ...). Same evaluator, same `Solver` protocol."""

from __future__ import annotations

from planner.baselines.aco import ACO, ACOParams
from planner.baselines.decode import DECODERS, PENALTY, Decoder, DecoderName, Scorer
from planner.baselines.ga import GA, GAParams
from planner.baselines.pso import PSO, PSOParams
from planner.search import Solver

ALGORITHMS = ("aco", "aco-improved", "ga", "pso")


def baseline(algorithm: str, decoder: DecoderName, paper_iterations: bool = True) -> Solver:
    """A baseline with the paper's parameters, decoding the paper's way or through our split; without
    `paper_iterations` it runs until the `Stop` alone ends it (for comparisons at equal budgets)."""
    if algorithm in ("aco", "aco-improved"):
        aco = ACOParams() if paper_iterations else ACOParams(iterations=None)
        return ACO(algorithm == "aco-improved", decoder, aco)
    if algorithm == "ga":
        return GA(decoder, GAParams() if paper_iterations else GAParams(generations=None))
    if algorithm == "pso":
        return PSO(decoder, PSOParams() if paper_iterations else PSOParams(iterations=None))
    raise ValueError(f"unknown baseline '{algorithm}'; choose one of {', '.join(ALGORITHMS)}")


def solver_name(algorithm: str, decoder: DecoderName) -> str:
    """The registered name: the algorithm, with "+split" when it decodes through our split."""
    return algorithm + ("" if decoder == "paper" else "+split")


def parse_solver_name(name: str) -> tuple[str, DecoderName]:
    """(algorithm, decoder) of a registered baseline name such as "ga+split"."""
    algorithm, plus, rest = name.partition("+")
    if algorithm not in ALGORITHMS or (plus and rest != "split"):
        raise ValueError(f"'{name}' is not a baseline; baselines are {', '.join(BASELINES)}")
    return algorithm, "split" if plus else "paper"


BASELINES: dict[str, Solver] = {
    solver_name(name, decoder): baseline(name, decoder) for name in ALGORITHMS for decoder in DECODERS
}

__all__ = [
    "ACO",
    "ALGORITHMS",
    "BASELINES",
    "DECODERS",
    "GA",
    "PENALTY",
    "PSO",
    "ACOParams",
    "Decoder",
    "DecoderName",
    "GAParams",
    "PSOParams",
    "Scorer",
    "baseline",
    "parse_solver_name",
    "solver_name",
]
