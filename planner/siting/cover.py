"""Choosing hangars among candidate sites with HiGHS (highspy): set cover for the fewest hangars that reach
every tower, and p-median for the k sites with the least out-and-back distance subject to reach.

p-median (k sites):   min sum_{t,s} 2 d_ts x_ts
                      s.t. sum_s x_ts = 1 for every tower t   (x_ts only where site s reaches t)
                           x_ts <= y_s,  sum_s y_s = k,  y binary, 0 <= x <= 1
The out-and-back distance 2 d_ts is a proxy for planned distance (sorties share legs); the choice is then
checked by planning it.
"""

from __future__ import annotations

import highspy
import numpy as np
from scipy import sparse

from planner.siting.problem import SitingError


def _unreachable(reach: np.ndarray, tower_ids: tuple[str, ...]) -> None:
    bad = np.flatnonzero(~reach.any(axis=1))
    if len(bad):
        names = ", ".join(f"'{tower_ids[t]}'" for t in bad[:20]) + (" ..." if len(bad) > 20 else "")
        raise SitingError(
            f"{len(bad)} tower(s) cannot be reached within one battery from any candidate site: {names}"
        )


def _solve(
    cost: np.ndarray,
    integer: np.ndarray,
    rows: sparse.csr_matrix,
    row_lo: np.ndarray,
    row_hi: np.ndarray,
    time_limit_s: float,
) -> np.ndarray | None:
    """Solve min cost.x, row_lo <= rows.x <= row_hi, 0 <= x <= 1 (integer where asked); None if infeasible."""
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("time_limit", float(time_limit_s))
    h.setOptionValue("random_seed", 0)
    n = len(cost)
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = n, rows.shape[0]
    lp.col_cost_ = np.asarray(cost, float)
    lp.col_lower_, lp.col_upper_ = np.zeros(n), np.ones(n)
    lp.row_lower_, lp.row_upper_ = np.asarray(row_lo, float), np.asarray(row_hi, float)
    csc = rows.tocsc()
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = csc.indptr.astype(np.int32)
    lp.a_matrix_.index_ = csc.indices.astype(np.int32)
    lp.a_matrix_.value_ = csc.data.astype(float)
    lp.integrality_ = [
        highspy.HighsVarType.kInteger if i else highspy.HighsVarType.kContinuous for i in integer
    ]
    h.passModel(lp)
    h.run()
    status = h.getModelStatus()
    if status == highspy.HighsModelStatus.kInfeasible:
        return None
    if h.getInfo().primal_solution_status != 2:  # 2 = kSolutionStatusFeasible
        raise SitingError(
            f"the hangar MILP found no solution within {time_limit_s:g} s ({h.modelStatusToString(status)})"
        )
    return np.asarray(h.getSolution().col_value)


def min_cover(reach: np.ndarray, tower_ids: tuple[str, ...], time_limit_s: float = 30.0) -> np.ndarray:
    """Indices of the fewest candidate sites that together reach every tower (set cover)."""
    _unreachable(reach, tower_ids)
    n_t, n_s = reach.shape
    x = _solve(
        np.ones(n_s),
        np.ones(n_s, bool),
        sparse.csr_matrix(reach.astype(float)),
        np.ones(n_t),
        np.full(n_t, np.inf),
        time_limit_s,
    )
    assert x is not None  # every tower has a site, so opening all is feasible
    return np.flatnonzero(x > 0.5)


def p_median(
    dist: np.ndarray, reach: np.ndarray, k: int, tower_ids: tuple[str, ...], time_limit_s: float = 30.0
) -> np.ndarray:
    """Indices of k candidate sites minimising the total out-and-back distance, every tower reached."""
    n_t, n_s = reach.shape
    if not 1 <= k <= n_s:
        raise SitingError(f"k={k} hangars cannot be chosen from {n_s} candidate site(s)")
    _unreachable(reach, tower_ids)
    ti, si = np.nonzero(reach)
    n_x = len(ti)
    # columns: x (one per reachable pair), then y (one per site)
    cost = np.r_[2 * dist[ti, si], np.zeros(n_s)]
    integer = np.r_[np.zeros(n_x, bool), np.ones(n_s, bool)]
    assign = sparse.csr_matrix((np.ones(n_x), (ti, np.arange(n_x))), shape=(n_t, n_x + n_s))
    link = sparse.csr_matrix(
        (
            np.r_[np.ones(n_x), -np.ones(n_x)],
            (np.r_[np.arange(n_x), np.arange(n_x)], np.r_[np.arange(n_x), n_x + si]),
        ),
        shape=(n_x, n_x + n_s),
    )
    count = sparse.csr_matrix(
        (np.ones(n_s), (np.zeros(n_s, int), n_x + np.arange(n_s))), shape=(1, n_x + n_s)
    )
    rows = sparse.vstack([assign, link, count]).tocsr()
    lo = np.r_[np.ones(n_t), np.full(n_x, -np.inf), [k]]
    hi = np.r_[np.ones(n_t), np.zeros(n_x), [k]]
    x = _solve(cost, integer, rows, lo, hi, time_limit_s)
    if x is None:
        need = len(min_cover(reach, tower_ids, time_limit_s))
        raise SitingError(f"k={k} candidate sites cannot reach every tower: at least {need} are needed")
    return np.flatnonzero(x[n_x:] > 0.5)
