"""Single-view front ends: appearance features, segmentation, descriptors, matching."""

from mvrec.perception.configuration_space import (
    configuration_space,
    subsample_points,
)
from mvrec.perception.edges import (
    EdgeFeatures,
    edge_features,
    hull_mask,
)
from mvrec.perception.knn import (
    KnnResult,
    chi2_distances,
    emission_probabilities,
    knn_chi2,
)
from mvrec.perception.kuiper import (
    KuiperReferences,
    ecdf_grid,
    kuiper_probability,
    kuiper_statistic,
    kuiper_test,
)
from mvrec.perception.segmentation import (
    Cluster,
    SegmentationConfig,
    SupportPlane,
    estimate_support_plane,
    points_from_depth_pixels,
    segment_clusters,
)
from mvrec.perception.vfh import (
    VFH_BINS,
    VFH_LAYOUT,
    vfh,
    vfh_pair_features,
)

__all__ = [
    "VFH_BINS",
    "VFH_LAYOUT",
    "Cluster",
    "EdgeFeatures",
    "KnnResult",
    "KuiperReferences",
    "SegmentationConfig",
    "SupportPlane",
    "chi2_distances",
    "configuration_space",
    "ecdf_grid",
    "edge_features",
    "emission_probabilities",
    "estimate_support_plane",
    "hull_mask",
    "knn_chi2",
    "kuiper_probability",
    "kuiper_statistic",
    "kuiper_test",
    "points_from_depth_pixels",
    "segment_clusters",
    "subsample_points",
    "vfh",
    "vfh_pair_features",
]
