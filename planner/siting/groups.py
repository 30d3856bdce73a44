"""Paper section II, step 1: group towers in threes by proximity and take each group's centre.

Grouping minimises the total perimeter of the groups (sum of pairwise distances inside each group): a
greedy start (the tower farthest from the others' centroid takes its two nearest free neighbours) is
improved by swapping towers between nearby groups until no swap shortens the total. With n not a multiple
of three, the remaining one or two towers form the last group, as in the paper.

A group's centre is the circumcentre of its triangle (equidistant from the three towers). For collinear
or nearly collinear towers the circumcentre runs off to infinity, so the centroid is used instead when the
triangle's largest angle exceeds 150 degrees (equivalently, circumradius > longest side). Groups of two
take their midpoint, a lone tower itself.
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.spatial import cKDTree

NEIGHBOUR_GROUPS = 6


def _spread(xy: np.ndarray, members: tuple[int, ...]) -> float:
    return float(sum(np.linalg.norm(xy[a] - xy[b]) for a, b in itertools.combinations(members, 2)))


def _greedy(xy: np.ndarray) -> list[list[int]]:
    free = set(range(len(xy)))
    groups: list[list[int]] = []
    while free:
        idx = np.fromiter(free, dtype=np.int64)
        centre = xy[idx].mean(axis=0)
        seed = int(idx[np.argmax(np.linalg.norm(xy[idx] - centre, axis=1))])
        others = idx[idx != seed]
        near = others[np.argsort(np.linalg.norm(xy[others] - xy[seed], axis=1), kind="stable")[:2]]
        group = [seed, *(int(t) for t in near)]
        groups.append(group)
        free.difference_update(group)
    return groups


def group_in_threes(xy: np.ndarray) -> list[tuple[int, ...]]:
    """Tower indices grouped by proximity: groups of three, the last of one or two if n % 3 != 0."""
    xy = np.asarray(xy, dtype=float)
    if len(xy) == 0:
        return []
    groups = _greedy(xy)
    improved = True
    while improved:
        improved = False
        centres = np.array([xy[g].mean(axis=0) for g in groups])
        tree = cKDTree(centres)
        k = min(NEIGHBOUR_GROUPS + 1, len(groups))
        _, neighbours = tree.query(centres, k=k)
        for a, row in enumerate(np.atleast_2d(neighbours)):
            for b in (int(v) for v in np.atleast_1d(row)):
                if b <= a:
                    continue
                ga, gb = groups[a], groups[b]
                base = _spread(xy, tuple(ga)) + _spread(xy, tuple(gb))
                for i, j in itertools.product(range(len(ga)), range(len(gb))):
                    na, nb = ga.copy(), gb.copy()
                    na[i], nb[j] = gb[j], ga[i]
                    if _spread(xy, tuple(na)) + _spread(xy, tuple(nb)) < base - 1e-9:
                        groups[a], groups[b] = ga, gb = na, nb
                        base = _spread(xy, tuple(ga)) + _spread(xy, tuple(gb))
                        improved = True
    return [tuple(sorted(g)) for g in groups]


def group_centre(points: np.ndarray) -> np.ndarray:
    """Circumcentre of three points (centroid if nearly collinear), midpoint of two, or the point."""
    p = np.asarray(points, dtype=float)
    if len(p) != 3:
        return np.asarray(p.mean(axis=0), dtype=float)
    a, b, c = p
    sides = [np.linalg.norm(b - c), np.linalg.norm(c - a), np.linalg.norm(a - b)]
    cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    if cross == 0:
        return np.asarray(p.mean(axis=0), dtype=float)
    radius = sides[0] * sides[1] * sides[2] / (2 * abs(cross))
    if radius > max(sides):
        return np.asarray(p.mean(axis=0), dtype=float)
    sq = (a**2).sum(), (b**2).sum(), (c**2).sum()
    d = 2 * cross
    ux = (sq[0] * (b[1] - c[1]) + sq[1] * (c[1] - a[1]) + sq[2] * (a[1] - b[1])) / d
    uy = (sq[0] * (c[0] - b[0]) + sq[1] * (a[0] - c[0]) + sq[2] * (b[0] - a[0])) / d
    return np.array([ux, uy])


def group_centres(xy: np.ndarray, groups: list[tuple[int, ...]]) -> np.ndarray:
    """(G, 2) centres of the groups."""
    return np.array([group_centre(np.asarray(xy)[list(g)]) for g in groups]).reshape(len(groups), 2)
