"""Single-view front ends: appearance features, segmentation, descriptors, matching."""

from mvrec.perception.configuration_space import configuration_space, subsample_points
from mvrec.perception.edges import EdgeFeatures, edge_features, hull_mask
from mvrec.perception.kuiper import (
    KuiperReferences,
    ecdf_grid,
    kuiper_probability,
    kuiper_statistic,
    kuiper_test,
)

__all__ = [
    "EdgeFeatures",
    "KuiperReferences",
    "configuration_space",
    "ecdf_grid",
    "edge_features",
    "hull_mask",
    "kuiper_probability",
    "kuiper_statistic",
    "kuiper_test",
    "subsample_points",
]
