"""Pipelines (DESIGN §2): each system of the papers as a :class:`~mvrec.data.Recognizer`."""

from mvrec.pipelines.appearance_database import (
    AppearanceDatabase,
    AppearanceFeatures,
    AppearanceViews,
    ViewGeometry,
    build_database,
    read_views,
    render_views,
    roi_points,
    write_views,
)
from mvrec.pipelines.cooperative import (
    MODES,
    CooperativeConfig,
    CooperativeRecognizer,
    CooperativeStep,
    roi_hypotheses,
    shift_aspects,
    triangulate_rays,
)
from mvrec.pipelines.odometry_hmm import (
    OdometryHmmConfig,
    OdometryHmmRecognizer,
    SingleViewVfhRecognizer,
)
from mvrec.pipelines.vfh_aspects import (
    AspectDatabase,
    aspects_from_clouds,
    learn_aspects,
    support_plane_from_pose,
)

__all__ = [
    "MODES",
    "AppearanceDatabase",
    "AppearanceFeatures",
    "AppearanceViews",
    "AspectDatabase",
    "CooperativeConfig",
    "CooperativeRecognizer",
    "CooperativeStep",
    "OdometryHmmConfig",
    "OdometryHmmRecognizer",
    "SingleViewVfhRecognizer",
    "ViewGeometry",
    "aspects_from_clouds",
    "build_database",
    "learn_aspects",
    "read_views",
    "render_views",
    "roi_hypotheses",
    "roi_points",
    "shift_aspects",
    "support_plane_from_pose",
    "triangulate_rays",
    "write_views",
]
