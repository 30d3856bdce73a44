"""Optimal battery swaps for a fixed tower order (the "split" of route-first, cluster-second).

Dynamic programming over (position in the order, hangar the UAV stands at): a sortie covers the next
towers of the order, departs from the hangar the previous sortie landed at and lands at any candidate
hangar within the energy budget. The cost of a sortie is its distance plus, for the latency risk term, its
towers' risk-weighted arrival times and the delay it causes every later tower, which makes the DP exact
for both objectives (the ratio term depends on the order alone and is added by the caller).

Hangar departure limits are enforced exactly by carrying the departures per limited hangar in the state
(a mixed-radix code) while that state space stays small; beyond that, by Lagrangian penalties on the
departures of over-used hangars, which is a heuristic.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

from planner.kernel import KernelData

INF = 1e300
MAX_EXACT_CODES = 4096
LAGRANGE_ROUNDS = 25


@dataclass(frozen=True)
class SplitResult:
    """Sortie k inspects `order[starts[k]:starts[k+1]]`, departing hangar `hangars[k]`, landing at
    `hangars[k+1]` (hangar indices, 0..m-1). `cost` excludes the ratio term; `inf` means infeasible."""

    cost: float
    starts: np.ndarray
    hangars: np.ndarray

    @property
    def feasible(self) -> bool:
        return bool(np.isfinite(self.cost))


@njit(cache=True)
def split_kernel(
    order,
    dist,
    risk,
    insp,
    near,
    n,
    start,
    speed,
    usable,
    takeoff,
    fixed,
    maxt,
    cd,
    cl,
    penalty,
    radix,
    limit,
):
    """DP over (position, hangar, departure code); returns the cost and the sorties found."""
    m = penalty.shape[0]
    codes = 1
    for h in range(m):
        if radix[h] > 0:
            codes *= limit[h] + 1
    f = np.full((n + 1, m, codes), INF)
    pred_i = np.full((n + 1, m, codes), -1, np.int64)
    pred_a = np.full((n + 1, m, codes), -1, np.int64)
    pred_c = np.full((n + 1, m, codes), -1, np.int64)
    f[0, start, 0] = 0.0
    suffix = np.zeros(n + 1)
    for p in range(n - 1, -1, -1):
        suffix[p] = suffix[p + 1] + risk[order[p]]
    kh = near.shape[1]
    for i in range(n):
        ti = order[i]
        for ai in range(kh):
            a = near[ti, ai]
            da = dist[n + a, ti]
            for code in range(codes):
                base = f[i, a, code]
                if base >= INF:
                    continue
                new_code = code
                if radix[a] > 0:
                    used = (code // radix[a]) % (limit[a] + 1)
                    if used >= limit[a]:
                        continue
                    new_code = code + radix[a]
                elif limit[a] <= 0:
                    continue
                inner = 0.0
                inspsum = 0.0
                g = 0.0
                pseg = 0.0
                prev = ti
                for j in range(i, min(n, i + maxt)):
                    tj = order[j]
                    if j > i:
                        inner += dist[prev, tj]
                    g += risk[tj] * (inner / speed + inspsum)
                    pseg += risk[tj]
                    inspsum += insp[tj]
                    prev = tj
                    e0 = fixed + inspsum + (da + inner) / speed
                    if e0 > usable + 1e-9:
                        break
                    for bi in range(kh):
                        b = near[tj, bi]
                        db = dist[tj, n + b]
                        e = e0 + db / speed
                        if e > usable + 1e-9:
                            break
                        cost = base + cd * (da + inner + db) + penalty[a]
                        if cl != 0.0:
                            cost += cl * (pseg * (takeoff + da / speed) + g + e * suffix[j + 1])
                        if cost < f[j + 1, b, new_code]:
                            f[j + 1, b, new_code] = cost
                            pred_i[j + 1, b, new_code] = i
                            pred_a[j + 1, b, new_code] = a
                            pred_c[j + 1, b, new_code] = code
    best = INF
    bb = -1
    bc = -1
    for b in range(m):
        for code in range(codes):
            if f[n, b, code] < best:
                best = f[n, b, code]
                bb = b
                bc = code
    if bb < 0:
        return INF, np.zeros(0, np.int64), np.zeros(0, np.int64)
    count = 0
    j, b, code = n, bb, bc
    while j > 0:
        count += 1
        i = pred_i[j, b, code]
        a = pred_a[j, b, code]
        code = pred_c[j, b, code]
        j, b = i, a
    starts = np.empty(count + 1, np.int64)
    hangars = np.empty(count + 1, np.int64)
    starts[count] = n
    hangars[count] = bb
    j, b, code = n, bb, bc
    k = count
    while j > 0:
        k -= 1
        i = pred_i[j, b, code]
        a = pred_a[j, b, code]
        code = pred_c[j, b, code]
        starts[k] = i
        hangars[k] = a
        j, b = i, a
    return best, starts, hangars


def departure_radix(limits: np.ndarray, n: int) -> tuple[np.ndarray, int]:
    """The mixed-radix digit of each hangar whose departure limit can bind (limit <= n towers; 0 for the
    others) and the number of codes they make: the state the exact split carries."""
    radix = np.zeros(limits.shape[0], np.int64)
    codes = 1
    for h in np.flatnonzero(limits <= n):
        radix[h] = codes
        codes *= int(limits[h]) + 1
    return radix, codes


@njit(cache=True)
def split_cost(order, dist, risk, insp, near, n, start, speed, usable, takeoff, fixed, maxt, cd, cl, limits,
               radix, exact):  # fmt: skip
    """`split(...).cost` for one order inside numba loops: the plain split, then, if it over-uses a
    hangar, the exact one with departures counted (`radix`). INF when no split flies the order; NaN when
    the exact split would be too big (`exact` False) and the caller must run the Lagrangian `split`."""
    m = limits.shape[0]
    cost, _, hangars = split_kernel(
        order, dist, risk, insp, near, n, start, speed, usable, takeoff, fixed, maxt, cd, cl, np.zeros(m),
        np.zeros(m, np.int64), limits,
    )  # fmt: skip
    if cost >= INF:
        return INF
    used = np.zeros(m, np.int64)
    for k in range(hangars.shape[0] - 1):
        used[hangars[k]] += 1
    if np.all(used <= limits):
        return cost
    if not exact:
        return np.nan
    cost, _, _ = split_kernel(
        order, dist, risk, insp, near, n, start, speed, usable, takeoff, fixed, maxt, cd, cl, np.zeros(m),
        radix, limits,
    )  # fmt: skip
    return cost


def _departures(result_hangars: np.ndarray, m: int) -> np.ndarray:
    return np.bincount(result_hangars[:-1], minlength=m)


def split(data: KernelData, order: np.ndarray) -> SplitResult:
    """The cheapest battery-swap plan for `order` (tower node numbers) under energy and departure limits."""
    order = np.ascontiguousarray(order, dtype=np.int64)
    m = data.m
    zero = np.zeros(m)
    no_radix = np.zeros(m, np.int64)

    def run(penalty: np.ndarray, radix: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        cost, starts, hangars = split_kernel(
            order,
            data.dist,
            data.risk,
            data.inspect_s,
            data.near_hangars,
            data.n,
            data.start,
            data.speed,
            data.usable_s,
            data.takeoff_s,
            data.fixed_s,
            data.max_towers,
            data.coef_distance,
            data.coef_latency,
            penalty,
            radix,
            data.limits,
        )
        return (float(cost) if cost < INF else float("inf")), starts, hangars

    cost, starts, hangars = run(zero, no_radix)
    if not np.isfinite(cost) or np.all(_departures(hangars, m) <= data.limits):
        return SplitResult(cost, starts, hangars)
    radix, codes = departure_radix(data.limits, data.n)
    if codes <= MAX_EXACT_CODES:
        cost, starts, hangars = run(zero, radix)
        return SplitResult(cost, starts, hangars)
    return _lagrangian(data, run)


def _lagrangian(
    data: KernelData, run: Callable[[np.ndarray, np.ndarray], tuple[float, np.ndarray, np.ndarray]]
) -> SplitResult:
    """Penalise departures of over-used hangars until the relaxed split respects every limit."""
    m = data.m
    penalty = np.zeros(m)
    step = max(data.coef_distance, 1e-12) * float(np.median(data.dist[: data.n, data.n :]))
    no_radix = np.zeros(m, np.int64)
    best = SplitResult(INF, np.zeros(0, np.int64), np.zeros(0, np.int64))
    for _ in range(LAGRANGE_ROUNDS):
        cost, starts, hangars = run(penalty, no_radix)
        if not np.isfinite(cost):
            break
        used = _departures(hangars, m)
        over = used > data.limits
        if not over.any():
            true_cost = cost - float(penalty[hangars[:-1]].sum())
            if true_cost < best.cost:
                best = SplitResult(true_cost, starts, hangars)
            break
        penalty[over] += step
        step *= 1.5
    return best


@njit(cache=True)
def ratio_sum(order, risk):
    """The paper's risk term: sum of P_next / P_current over consecutive towers of `order`."""
    total = 0.0
    for k in range(order.shape[0] - 1):
        total += risk[order[k + 1]] / risk[order[k]]
    return total


def to_route(data: KernelData, order: np.ndarray, result: SplitResult) -> list[int]:
    """Node numbers of the route: hangar, towers of sortie 1, hangar, ..., final hangar."""
    nodes: list[int] = []
    for k in range(len(result.starts) - 1):
        nodes.append(data.n + int(result.hangars[k]))
        nodes.extend(int(t) for t in order[result.starts[k] : result.starts[k + 1]])
    nodes.append(data.n + int(result.hangars[-1]))
    return nodes
