"""Optimal battery swaps for a fixed tower order (the "split" of route-first, cluster-second).

Dynamic programming over (position in the order, hangar the UAV stands at): a sortie covers the next
towers of the order, departs from the hangar the previous sortie landed at and lands at one of the
candidate hangars of its last tower (`KernelData.near_hangars`) within the energy budget. The state keeps
the landing hangar as its slot among those candidates, so memory grows with towers x candidates, not
towers x hangars. The cost of a sortie is its distance plus, for the latency risk term, its towers'
risk-weighted arrival times and the delay it causes every later tower, which makes the DP exact for both
objectives (the ratio term depends on the order alone and is added by the caller).

Hangar departure limits are enforced exactly by carrying the departures of limited hangars in the state (a
mixed-radix code). Only the limits that bind are carried: the plain split runs first, every hangar it
over-uses is added to the carried set, and the DP runs again until its split respects every limit (an
optimum of a relaxation that is feasible is optimal). When the carried set grows too large, Lagrangian
penalties on the departures of over-used hangars take over, which is a heuristic.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

from planner.flight import CRUISE, FLAT, node_leg_s
from planner.kernel import KernelData, leg_m

INF = np.inf
MAX_EXACT_CODES = 4096
MAX_EXACT_CELLS = 250_000  # DP cells (positions x candidate slots x codes): about 10 ms of exact split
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
        return bool(np.isfinite(self.cost)) and self.hangars.shape[0] >= 2


NO_SPLIT = SplitResult(INF, np.zeros(0, np.int64), np.zeros(0, np.int64))


@njit(cache=True, nogil=True)
def split_kernel(
    order,
    xy,
    wp,
    lift,
    fm,
    up,
    down,
    risk,
    insp,
    near,
    n,
    start,
    usable,
    maxt,
    cd,
    cl,
    penalty,
    radix,
    limit,
):
    """DP over (position, landing slot, departure code); returns the cost and the sorties found."""
    m = penalty.shape[0]
    kh = near.shape[1]
    flat = fm[FLAT] > 0.0
    nearest_first = flat and np.all(down == down[0])  # landing costs grow along the candidates
    codes = 1
    for h in range(m):
        if radix[h] > 0:
            codes *= limit[h] + 1
    f = np.full((n + 1, kh, codes), INF)
    pred_i = np.full((n + 1, kh, codes), -1, np.int64)
    pred_s = np.full((n + 1, kh, codes), -1, np.int64)
    pred_c = np.full((n + 1, kh, codes), -1, np.int64)
    f[0, 0, 0] = 0.0
    suffix = np.zeros(n + 1)
    for p in range(n - 1, -1, -1):
        suffix[p] = suffix[p + 1] + risk[order[p]]
    for i in range(n):
        ti = order[i]
        for s in range(1 if i == 0 else kh):
            a = start if i == 0 else near[order[i - 1], s]
            if limit[a] <= 0:
                continue
            da = leg_m(xy, n + a, ti)
            ta = up[a] + (
                da / fm[CRUISE] if flat else node_leg_s(fm, wp, lift, n + a, ti)
            )  # arming to arrival at the first tower
            for code in range(codes):
                base = f[i, s, code]
                if base == INF:
                    continue
                new_code = code
                if radix[a] > 0:
                    used = (code // radix[a]) % (limit[a] + 1)
                    if used >= limit[a]:
                        continue
                    new_code = code + radix[a]
                inner = 0.0
                tin = 0.0
                inspsum = 0.0
                g = 0.0
                pseg = 0.0
                prev = ti
                for j in range(i, min(n, i + maxt)):
                    tj = order[j]
                    if j > i:
                        step = leg_m(xy, prev, tj)
                        inner += step
                        tin += step / fm[CRUISE] if flat else node_leg_s(fm, wp, lift, prev, tj)
                    g += risk[tj] * (tin + inspsum)
                    pseg += risk[tj]
                    inspsum += insp[tj]
                    prev = tj
                    e0 = ta + tin + inspsum
                    if e0 > usable + 1e-9:
                        break
                    for bi in range(kh):
                        b = near[tj, bi]
                        db = leg_m(xy, tj, n + b)
                        back = db / fm[CRUISE] if flat else node_leg_s(fm, wp, lift, tj, n + b)
                        e = e0 + back + down[b]
                        if e > usable + 1e-9:
                            if nearest_first:
                                break  # the candidates come nearest first: the rest cost more
                            continue  # in 3-D a farther hangar may be cheaper to reach (wind, heights)
                        cost = base + cd * (da + inner + db) + penalty[a]
                        if cl != 0.0:
                            cost += cl * (pseg * ta + g + e * suffix[j + 1])
                        if cost < f[j + 1, bi, new_code]:
                            f[j + 1, bi, new_code] = cost
                            pred_i[j + 1, bi, new_code] = i
                            pred_s[j + 1, bi, new_code] = s
                            pred_c[j + 1, bi, new_code] = code
    best = INF
    bs = -1
    bc = -1
    for s in range(kh):
        for code in range(codes):
            if f[n, s, code] < best:
                best = f[n, s, code]
                bs = s
                bc = code
    if bs < 0:
        return INF, np.zeros(0, np.int64), np.zeros(0, np.int64)
    count = 0
    j, s, code = n, bs, bc
    while j > 0:
        count += 1
        i = pred_i[j, s, code]
        s, code = pred_s[j, s, code], pred_c[j, s, code]
        j = i
    starts = np.empty(count + 1, np.int64)
    hangars = np.empty(count + 1, np.int64)
    starts[count] = n
    hangars[count] = near[order[n - 1], bs]
    j, s, code = n, bs, bc
    k = count
    while j > 0:
        k -= 1
        i = pred_i[j, s, code]
        s, code = pred_s[j, s, code], pred_c[j, s, code]
        starts[k] = i
        hangars[k] = start if i == 0 else near[order[i - 1], s]
        j = i
    return best, starts, hangars


def departure_radix(limits: np.ndarray, n: int, carried: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """The mixed-radix digit of each carried hangar whose departure limit can bind (limit <= n towers; 0
    for the others) and the number of codes they make: the state the exact split carries. `carried`
    (a boolean mask) restricts the hangars; by default all are. Past `MAX_EXACT_CODES` the count is
    returned with no digits: that exact split is out of reach."""
    mask = limits <= n if carried is None else carried & (limits <= n)
    radix = np.zeros(limits.shape[0], np.int64)
    codes = 1  # a Python int: the count may pass int64 before it is compared
    for h in np.flatnonzero(mask):
        radix[h] = codes
        codes *= int(limits[h]) + 1
        if codes > MAX_EXACT_CODES:
            return np.zeros(limits.shape[0], np.int64), codes
    return radix, codes


def exact_fits(n: int, candidates: int, codes: int) -> bool:
    """Whether an exact split with `codes` departure codes stays within the DP's size limits."""
    return codes <= MAX_EXACT_CODES and (n + 1) * candidates * codes <= MAX_EXACT_CELLS


@njit(cache=True, nogil=True)
def split_cost(order, xy, wp, lift, fm, up, down, risk, insp, near, n, start, usable, maxt, cd, cl,
               limits, radix, exact):  # fmt: skip
    """`split(...).cost` for one order inside numba loops: the plain split, then, if it over-uses a
    hangar, the exact one with departures counted (`radix`). INF when no split flies the order; NaN when
    the exact split would be too big (`exact` False) and the caller must run the full `split`."""
    m = limits.shape[0]
    cost, _, hangars = split_kernel(
        order, xy, wp, lift, fm, up, down, risk, insp, near, n, start, usable, maxt, cd, cl, np.zeros(m),
        np.zeros(m, np.int64), limits,
    )  # fmt: skip
    if cost == INF:
        return INF
    used = np.zeros(m, np.int64)
    for k in range(hangars.shape[0] - 1):
        used[hangars[k]] += 1
    if np.all(used <= limits):
        return cost
    if not exact:
        return np.nan
    cost, _, _ = split_kernel(
        order, xy, wp, lift, fm, up, down, risk, insp, near, n, start, usable, maxt, cd, cl, np.zeros(m),
        radix, limits,
    )  # fmt: skip
    return cost


def _departures(result_hangars: np.ndarray, m: int) -> np.ndarray:
    return np.bincount(result_hangars[:-1], minlength=m)


Run = Callable[[np.ndarray, np.ndarray], SplitResult]


def split(
    data: KernelData,
    order: np.ndarray,
    deadline: float = np.inf,
    penalties: np.ndarray | None = None,
    cutoff: float = np.inf,
) -> SplitResult:
    """The cheapest battery-swap plan for `order` (tower node numbers) under energy and departure limits.

    The Lagrangian rounds stop at `deadline` (a `time.perf_counter()` value) with what they have. A search
    that splits many similar orders passes `penalties` (one per hangar, updated in place): the rounds
    then start from the departure penalties that worked last time. With a `cutoff`, a search asks only
    for a split cheaper than that: as soon as a relaxation (fewer limits carried) costs at least
    `cutoff`, none is, and the answer is `NO_SPLIT` without the costlier exact rounds."""
    order = np.ascontiguousarray(order, dtype=np.int64)
    m = data.m
    zero = np.zeros(m)

    def run(penalty: np.ndarray, radix: np.ndarray) -> SplitResult:
        cost, starts, hangars = split_kernel(
            order,
            data.xy,
            data.wp,
            data.lift,
            data.fm,
            data.up_s,
            data.down_s,
            data.risk,
            data.inspect_s,
            data.near_hangars,
            data.n,
            data.start,
            data.usable_s,
            data.max_towers,
            data.coef_distance,
            data.coef_latency,
            penalty,
            radix,
            data.limits,
        )
        return SplitResult(float(cost), starts, hangars) if cost < INF else NO_SPLIT

    result = run(zero, np.zeros(m, np.int64))
    carried = np.zeros(m, np.bool_)
    while result.feasible:
        if result.cost >= cutoff:
            return NO_SPLIT
        over = _departures(result.hangars, m) > data.limits
        if not over.any():
            return result
        carried |= over
        radix, codes = departure_radix(data.limits, data.n, carried)
        if not exact_fits(data.n, data.near_hangars.shape[1], codes):
            return _lagrangian(data, run, deadline, penalties)
        result = run(zero, radix)
    return NO_SPLIT


def _lagrangian(data: KernelData, run: Run, deadline: float, memory: np.ndarray | None) -> SplitResult:
    """Penalise departures of over-used hangars until the relaxed split respects every limit, starting
    from `memory` (and storing the penalties that worked there)."""
    m = data.m
    penalty = np.zeros(m) if memory is None else memory.copy()
    step = max(data.coef_distance, 1e-12) * float(np.median(data.near_hangar_m[:, 0]))
    no_radix = np.zeros(m, np.int64)
    for _ in range(LAGRANGE_ROUNDS):
        if time.perf_counter() > deadline:
            break
        result = run(penalty, no_radix)
        if not result.feasible:
            break
        over = _departures(result.hangars, m) > data.limits
        if not over.any():
            if memory is not None:
                memory[:] = penalty
            return SplitResult(result.cost - float(penalty[result.hangars[:-1]].sum()), result.starts,
                               result.hangars)  # fmt: skip
        penalty[over] += step
        step *= 1.5
    return NO_SPLIT


@njit(cache=True, nogil=True)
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
