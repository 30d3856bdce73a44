"""Paper section II, steps 2-5: k-means (scikit-learn) on the tower groups' centres gives k hangar sites."""

from __future__ import annotations

import numpy as np
from sklearn.cluster import KMeans

from planner.siting.problem import SitingError


def kmeans_sites(centres: np.ndarray, weights: np.ndarray, k: int, seed: int = 0) -> np.ndarray:
    """(k, 2) hangar positions: k-means of the group centres, each weighted by its number of towers."""
    centres = np.asarray(centres, dtype=float)
    groups = len(np.unique(centres, axis=0))
    if k < 1:
        raise SitingError(f"k must be >= 1, got {k}")
    if k > groups:
        raise SitingError(
            f"k={k} is larger than the number of distinct tower-group centres ({groups}): "
            f"at most {groups} hangars can be sited by k-means"
        )
    km = KMeans(n_clusters=k, n_init=10, random_state=seed).fit(centres, sample_weight=weights)
    return np.asarray(km.cluster_centers_, dtype=float)
