"""Local search on a route with fixed sorties and hangars: moves towers within and across sorties.

The route is a tower order cut into sorties (`starts`, `hangars` as from `split`). Moves, each tried for a
tower and its nearest towers (a granular neighbourhood): relocate before or after a neighbour, swap,
intra-sortie 2-opt, and or-opt of chains of two or three (reversed or not). A move changes at most two
sorties, so its effect on distance, sortie energy, the ratio term (the pairs around the changed sorties)
and the latency term (the changed sorties' arrival times, and the shift of every later sortie) is computed
in time proportional to the two sorties' lengths. First improvement; stops at a local optimum.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from planner.flight import CRUISE, FLAT, node_leg_s
from planner.kernel import CLOCK_EVERY, KernelData, clock_s, leg_m

INF = 1e300


@njit(cache=True, nogil=True)
def _sortie(buf, length, a, b, xy, wp, lift, risk, insp, n, fm, up, down):
    """Distance, duration (= energy), internal latency and risk sum of one sortie's content."""
    flat = fm[FLAT] > 0.0
    step = leg_m(xy, n + a, buf[0])
    d = step
    clock = up[a] + (
        step / fm[CRUISE] if flat else node_leg_s(fm, wp, lift, n + a, buf[0])
    )  # arming to arrival at the first tower
    lat = 0.0
    psum = 0.0
    inspsum = 0.0
    for k in range(length):
        t = buf[k]
        if k > 0:
            step = leg_m(xy, buf[k - 1], t)
            d += step
            clock += step / fm[CRUISE] if flat else node_leg_s(fm, wp, lift, buf[k - 1], t)
        lat += risk[t] * (clock + inspsum)
        psum += risk[t]
        inspsum += insp[t]
    step = leg_m(xy, buf[length - 1], n + b)
    d += step
    clock += (step / fm[CRUISE] if flat else node_leg_s(fm, wp, lift, buf[length - 1], n + b)) + down[b]
    return d, clock + inspsum, lat, psum


@njit(cache=True, nogil=True)
def _ratio_window(before, b1, l1, b2, l2, after, risk):
    """Ratio-term pairs over [before] + b1[:l1] + b2[:l2] + [after] (before/after < 0: absent)."""
    total = 0.0
    prev = before
    for k in range(l1 + l2):
        t = b1[k] if k < l1 else b2[k - l1]
        if prev >= 0:
            total += risk[t] / risk[prev]
        prev = t
    if after >= 0 and prev >= 0:
        total += risk[after] / risk[prev]
    return total


@njit(cache=True, nogil=True)
def _refresh(
    order,
    st,
    hs,
    xy,
    wp,
    lift,
    risk,
    insp,
    n,
    fm,
    up,
    down,
    pos,
    sid,
    sd,
    sdur,
    slat,
    sp,
    pbefore,
    tstart,
):
    """Recompute per-tower positions and per-sortie aggregates after a move."""
    ks = st.shape[0] - 1
    clock = 0.0
    pacc = 0.0
    for k in range(ks):
        length = st[k + 1] - st[k]
        seg = order[st[k] : st[k + 1]]
        d, dur, lat, ps = _sortie(seg, length, hs[k], hs[k + 1], xy, wp, lift, risk, insp, n, fm, up, down)
        sd[k] = d
        sdur[k] = dur
        slat[k] = lat
        sp[k] = ps
        pbefore[k] = pacc
        tstart[k] = clock
        pacc += ps
        clock += dur
        for p in range(st[k], st[k + 1]):
            pos[order[p]] = p
            sid[order[p]] = k
    pbefore[ks] = pacc


@njit(cache=True, nogil=True)
def _delta(
    x,
    y,
    bx,
    lx,
    by,
    ly,
    order,
    st,
    hs,
    xy,
    wp,
    lift,
    risk,
    insp,
    n,
    fm,
    usable,
    up,
    down,
    maxt,
    cd,
    cr,
    cl,
    sd,
    sdur,
    slat,
    sp,
    pbefore,
    tstart,
):
    """Change of the objective if sortie x (and y > x, or y < 0 for none) get the new contents."""
    if lx < 1 or lx > maxt:
        return INF
    dx, durx, latx, px = _sortie(bx, lx, hs[x], hs[x + 1], xy, wp, lift, risk, insp, n, fm, up, down)
    if durx > usable + 1e-9:
        return INF
    total_p = pbefore[st.shape[0] - 1]
    shift_x = durx - sdur[x]
    delta = cd * (dx - sd[x])
    lat_delta = (px * tstart[x] + latx) - (sp[x] * tstart[x] + slat[x])
    ox = order[st[x] : st[x + 1]]
    before_x = order[st[x] - 1] if st[x] > 0 else -1
    if y < 0:
        after = order[st[x + 1]] if st[x + 1] < n else -1
        lat_delta += shift_x * (total_p - pbefore[x + 1])
        if cr != 0.0:
            delta += cr * (
                _ratio_window(before_x, bx, lx, bx, 0, after, risk)
                - _ratio_window(before_x, ox, st[x + 1] - st[x], ox, 0, after, risk)
            )
        return delta + cl * lat_delta
    if ly < 1 or ly > maxt:
        return INF
    dy, dury, laty, py = _sortie(by, ly, hs[y], hs[y + 1], xy, wp, lift, risk, insp, n, fm, up, down)
    if dury > usable + 1e-9:
        return INF
    shift_y = dury - sdur[y]
    delta += cd * (dy - sd[y])
    lat_delta += shift_x * (pbefore[y] - pbefore[x + 1])
    lat_delta += (py * (tstart[y] + shift_x) + laty) - (sp[y] * tstart[y] + slat[y])
    lat_delta += (shift_x + shift_y) * (total_p - pbefore[y + 1])
    if cr != 0.0:
        oy = order[st[y] : st[y + 1]]
        after_y = order[st[y + 1]] if st[y + 1] < n else -1
        if y == x + 1:
            delta += cr * (
                _ratio_window(before_x, bx, lx, by, ly, after_y, risk)
                - _ratio_window(before_x, ox, st[x + 1] - st[x], oy, st[y + 1] - st[y], after_y, risk)
            )
        else:
            after_x = order[st[x + 1]]
            before_y = order[st[y] - 1]
            delta += cr * (
                _ratio_window(before_x, bx, lx, bx, 0, after_x, risk)
                - _ratio_window(before_x, ox, st[x + 1] - st[x], ox, 0, after_x, risk)
                + _ratio_window(before_y, by, ly, by, 0, after_y, risk)
                - _ratio_window(before_y, oy, st[y + 1] - st[y], oy, 0, after_y, risk)
            )
    return delta + cl * lat_delta


@njit(cache=True, nogil=True)
def _apply(order, st, x, y, bx, lx, by, ly, scratch):
    """Write the new contents of sorties x (and y) into `order`, shifting the sorties between."""
    ks = st.shape[0] - 1
    w = 0
    new_st = np.empty_like(st)
    for k in range(ks):
        new_st[k] = w
        if k == x:
            for q in range(lx):
                scratch[w] = bx[q]
                w += 1
        elif k == y:
            for q in range(ly):
                scratch[w] = by[q]
                w += 1
        else:
            for p in range(st[k], st[k + 1]):
                scratch[w] = order[p]
                w += 1
    new_st[ks] = w
    order[:] = scratch[: order.shape[0]]
    st[:] = new_st


@njit(cache=True, nogil=True)
def _copy_without(src, lo, hi, skip_lo, skip_hi, dst):
    """dst = src[lo:hi] without positions skip_lo..skip_hi-1; returns the length."""
    w = 0
    for p in range(lo, hi):
        if skip_lo <= p < skip_hi:
            continue
        dst[w] = src[p]
        w += 1
    return w


@njit(cache=True, nogil=True)
def _insert_chain(src, lo, hi, skip_lo, skip_hi, at, chain_src, c_lo, c_len, rev, dst):
    """dst = src[lo:hi] minus [skip_lo, skip_hi), with the chain inserted before global position `at`
    (at == hi appends). `chain_src[c_lo:c_lo+c_len]` is the chain, reversed when `rev`."""
    w = 0
    for p in range(lo, hi + 1):
        if p == at:
            for q in range(c_len):
                dst[w] = chain_src[c_lo + c_len - 1 - q] if rev else chain_src[c_lo + q]
                w += 1
        if p == hi:
            break
        if skip_lo <= p < skip_hi:
            continue
        dst[w] = src[p]
        w += 1
    return w


@njit(cache=True, nogil=True)
def _copy_range(src, lo, hi, dst):
    for p in range(lo, hi):
        dst[p - lo] = src[p]
    return hi - lo


@njit(cache=True, nogil=True)
def local_search_kernel(
    order,
    st,
    hs,
    visit,
    neighbours,
    xy,
    wp,
    lift,
    risk,
    insp,
    n,
    fm,
    usable,
    up,
    down,
    maxt,
    cd,
    cr,
    cl,
    max_passes,
    deadline,
):
    """Improve (order, st) in place by first-improvement moves until a local optimum or the `deadline`
    (a `time.perf_counter` value); returns the number applied and the number of moves evaluated."""
    ks = st.shape[0] - 1
    pos = np.empty(n, np.int64)
    sid = np.empty(n, np.int64)
    sd = np.empty(ks)
    sdur = np.empty(ks)
    slat = np.empty(ks)
    sp = np.empty(ks)
    pbefore = np.empty(ks + 1)
    tstart = np.empty(ks)
    bx = np.empty(n + 4, np.int64)
    by = np.empty(n + 4, np.int64)
    scratch = np.empty(n + 4, np.int64)
    _refresh(
        order,
        st,
        hs,
        xy,
        wp,
        lift,
        risk,
        insp,
        n,
        fm,
        up,
        down,
        pos,
        sid,
        sd,
        sdur,
        slat,
        sp,
        pbefore,
        tstart,
    )
    applied = 0
    evaluated = 0
    g = neighbours.shape[1]
    eps = -1e-10
    for _ in range(max_passes):
        improved = False
        for vi in range(n):
            if vi % CLOCK_EVERY == CLOCK_EVERY - 1 and clock_s() > deadline:
                return applied, evaluated
            t = visit[vi]
            for gi in range(g):
                u = neighbours[t, gi]
                pt = pos[t]
                pu = pos[u]
                a = sid[t]
                b = sid[u]
                x = min(a, b)
                y = max(a, b) if a != b else -1
                found = False
                # relocate (c = 1) and or-opt (c = 2, 3): the chain from t goes before or after u
                for c in range(1, 4):
                    if found or pt + c > st[a + 1] or (a == b and pt <= pu < pt + c):
                        break
                    for side in range(2):
                        if found:
                            break
                        at = pu + side
                        for rev in range(2 if c > 1 else 1):
                            if a == b:
                                lx = _insert_chain(
                                    order, st[a], st[a + 1], pt, pt + c, at, order, pt, c, rev == 1, bx
                                )
                                ly = 0
                            else:
                                la = _copy_without(order, st[a], st[a + 1], pt, pt + c, bx if a < b else by)
                                lb = _insert_chain(
                                    order,
                                    st[b],
                                    st[b + 1],
                                    -1,
                                    -1,
                                    at,
                                    order,
                                    pt,
                                    c,
                                    rev == 1,
                                    by if a < b else bx,
                                )
                                lx, ly = (la, lb) if a < b else (lb, la)
                            evaluated += 1
                            dlt = _delta(
                                x,
                                y,
                                bx,
                                lx,
                                by,
                                ly,
                                order,
                                st,
                                hs,
                                xy,
                                wp,
                                lift,
                                risk,
                                insp,
                                n,
                                fm,
                                usable,
                                up,
                                down,
                                maxt,
                                cd,
                                cr,
                                cl,
                                sd,
                                sdur,
                                slat,
                                sp,
                                pbefore,
                                tstart,
                            )
                            if dlt < eps:
                                found = True
                                break
                # swap t and u
                if not found:
                    if a == b:
                        lx = _copy_range(order, st[a], st[a + 1], bx)
                        bx[pt - st[a]] = u
                        bx[pu - st[a]] = t
                        ly = 0
                    else:
                        lx = _copy_range(order, st[x], st[x + 1], bx)
                        ly = _copy_range(order, st[y], st[y + 1], by)
                        if a < b:
                            bx[pt - st[a]] = u
                            by[pu - st[b]] = t
                        else:
                            bx[pu - st[b]] = t
                            by[pt - st[a]] = u
                    evaluated += 1
                    dlt = _delta(
                        x,
                        y,
                        bx,
                        lx,
                        by,
                        ly,
                        order,
                        st,
                        hs,
                        xy,
                        wp,
                        lift,
                        risk,
                        insp,
                        n,
                        fm,
                        usable,
                        up,
                        down,
                        maxt,
                        cd,
                        cr,
                        cl,
                        sd,
                        sdur,
                        slat,
                        sp,
                        pbefore,
                        tstart,
                    )
                    found = dlt < eps
                # 2-opt inside a sortie: reverse the stretch that makes t and u neighbours
                if not found and a == b:
                    p, q = min(pt, pu), max(pt, pu)
                    for variant in range(2):
                        lo, hi = (p + 1, q) if variant == 0 else (p, q - 1)
                        if hi - lo < 1:
                            continue
                        lx = _copy_range(order, st[a], st[a + 1], bx)
                        for k in range(hi - lo + 1):
                            bx[lo - st[a] + k] = order[hi - k]
                        evaluated += 1
                        dlt = _delta(
                            a,
                            -1,
                            bx,
                            lx,
                            by,
                            0,
                            order,
                            st,
                            hs,
                            xy,
                            wp,
                            lift,
                            risk,
                            insp,
                            n,
                            fm,
                            usable,
                            up,
                            down,
                            maxt,
                            cd,
                            cr,
                            cl,
                            sd,
                            sdur,
                            slat,
                            sp,
                            pbefore,
                            tstart,
                        )
                        if dlt < eps:
                            found = True
                            break
                        ly = 0
                if found:
                    _apply(order, st, x, y, bx, lx, by, ly, scratch)
                    _refresh(
                        order,
                        st,
                        hs,
                        xy,
                        wp,
                        lift,
                        risk,
                        insp,
                        n,
                        fm,
                        up,
                        down,
                        pos,
                        sid,
                        sd,
                        sdur,
                        slat,
                        sp,
                        pbefore,
                        tstart,
                    )
                    applied += 1
                    improved = True
        if not improved:
            break
    return applied, evaluated


def local_search(
    data: KernelData,
    order: np.ndarray,
    starts: np.ndarray,
    hangars: np.ndarray,
    neighbours: np.ndarray,
    rng: np.random.Generator,
    max_passes: int = 50,
    deadline: float = np.inf,
) -> tuple[np.ndarray, np.ndarray, int]:
    """A locally optimal (order, starts) for the given sortie hangars, or the best reached by `deadline`
    (a `time.perf_counter` value), and the number of moves evaluated; inputs are not modified."""
    if len(starts) < 2:
        raise ValueError("the local search needs a route of at least one sortie (a feasible split)")
    order = np.array(order, dtype=np.int64)
    starts = np.array(starts, dtype=np.int64)
    visit = rng.permutation(data.n).astype(np.int64)
    _applied, evaluated = local_search_kernel(
        order,
        starts,
        np.asarray(hangars, np.int64),
        visit,
        neighbours,
        data.xy,
        data.wp,
        data.lift,
        data.risk,
        data.inspect_s,
        data.n,
        data.fm,
        data.usable_s,
        data.up_s,
        data.down_s,
        data.max_towers,
        data.coef_distance,
        data.coef_ratio,
        data.coef_latency,
        max_passes,
        deadline,
    )
    return order, starts, int(evaluated)


def tower_neighbours(data: KernelData, size: int = 15) -> np.ndarray:
    """For each tower, its `size` nearest other towers (the granular neighbourhood)."""
    n = data.n
    k = min(size, n - 1)
    if k <= 0:
        return np.zeros((n, 0), np.int64)
    _, idx = cKDTree(data.xy[:n]).query(data.xy[:n], k=k + 1)
    keep = idx != np.arange(n)[:, None]  # drop each tower itself (a coincident tower may come first)
    keep[keep.sum(axis=1) > k, -1] = False
    return np.ascontiguousarray(idx[keep].reshape(n, k).astype(np.int64))
