"""Likelihood of a pose given silhouettes: the bi-directional silhouette cost of each view
(paper section 2.3), the optional edge term (Deutscher and Reid; HumanEva section 5.2) and the
fusion of views, equal (eq. 7) or view adaptive (eqs. 8-9).

Layer 2: knows the body, cameras and rasteriser, not the filter.
"""

from humantrack.likelihood.edge import edge_costs, edge_map
from humantrack.likelihood.fusion import (
    ViewWeights,
    equal_weights,
    fuse_equal,
    fuse_weighted,
    view_weights,
)
from humantrack.likelihood.silhouette import (
    DEFAULT_WEIGHTS,
    overlap_counts,
    silhouette_costs,
    view_costs,
)

__all__ = [
    "DEFAULT_WEIGHTS",
    "ViewWeights",
    "edge_costs",
    "edge_map",
    "equal_weights",
    "fuse_equal",
    "fuse_weighted",
    "overlap_counts",
    "silhouette_costs",
    "view_costs",
    "view_weights",
]
