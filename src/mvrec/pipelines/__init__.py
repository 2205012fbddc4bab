"""Pipelines (DESIGN §2): each system of the papers as a :class:`~mvrec.data.Recognizer`.

Two modules define a ``build_database``; here each has its own name:

* :func:`build_appearance_database` — :func:`mvrec.pipelines.appearance_database.build_database`,
  the appearance (edge point set) database of the cooperative pipeline;
* :func:`build_featint_database` — :func:`mvrec.pipelines.featint.build_database`, the
  local-feature database of the temporal-integration pipelines (``featint``,
  ``single_view``, ``hypothesis_projection``; :func:`make_recognizer`).

``mvrec.pipelines.build_database`` stays the **appearance** database's, as it always was, so
existing imports keep working; prefer the two names above, or import ``build_database`` from its
module.
"""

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
from mvrec.pipelines.appearance_database import build_database as build_appearance_database
from mvrec.pipelines.cooperative import (
    MODES,
    CooperativeConfig,
    CooperativeRecognizer,
    CooperativeStep,
    roi_hypotheses,
    shift_aspects,
    triangulate_rays,
)
from mvrec.pipelines.featint import (
    PIPELINE_NAMES,
    FeatIntConfig,
    FeatIntDatabase,
    FeatIntRecognizer,
    HypothesisProjectionRecognizer,
    SingleViewRecognizer,
    camera_pose_of,
    database_from_features,
    make_recognizer,
    models_for_bench,
)
from mvrec.pipelines.featint import build_database as build_featint_database
from mvrec.pipelines.feature_database import (
    BuildSummary,
    CloudModel,
    FeatureDatabase,
    TrainingConfig,
    build_feature_database,
    model_features,
    models_from_folder,
    training_poses,
)
from mvrec.pipelines.ignorance import (
    OFFICE_ALTITUDES,
    OFFICE_PART_WEIGHTS,
    OFFICE_RELATION_PRIORS,
    IgnoranceConfig,
    IgnoranceKnowledge,
    IgnoranceRecognizer,
    ObjectTrack,
    ViewEvidence,
    ViewHypothesis,
    cautious_binary,
    detect_relations,
    group_ground_truth,
    group_parts,
    office_knowledge,
    single_part,
    train_ignorance,
)
from mvrec.pipelines.odometry_hmm import (
    OdometryHmmConfig,
    OdometryHmmRecognizer,
    OversizedClusterWarning,
    SingleViewVfhRecognizer,
)
from mvrec.pipelines.vfh_aspects import (
    BASE_TOLERANCE,
    AspectDatabase,
    aspects_from_clouds,
    check_standing_on_floor,
    learn_aspects,
    support_plane_from_pose,
)

__all__ = [
    "BASE_TOLERANCE",
    "MODES",
    "OFFICE_ALTITUDES",
    "OFFICE_PART_WEIGHTS",
    "OFFICE_RELATION_PRIORS",
    "PIPELINE_NAMES",
    "AppearanceDatabase",
    "AppearanceFeatures",
    "AppearanceViews",
    "AspectDatabase",
    "BuildSummary",
    "CloudModel",
    "CooperativeConfig",
    "CooperativeRecognizer",
    "CooperativeStep",
    "FeatIntConfig",
    "FeatIntDatabase",
    "FeatIntRecognizer",
    "FeatureDatabase",
    "HypothesisProjectionRecognizer",
    "IgnoranceConfig",
    "IgnoranceKnowledge",
    "IgnoranceRecognizer",
    "ObjectTrack",
    "OdometryHmmConfig",
    "OdometryHmmRecognizer",
    "OversizedClusterWarning",
    "SingleViewRecognizer",
    "SingleViewVfhRecognizer",
    "TrainingConfig",
    "ViewEvidence",
    "ViewGeometry",
    "ViewHypothesis",
    "aspects_from_clouds",
    "build_appearance_database",
    "build_database",
    "build_featint_database",
    "build_feature_database",
    "camera_pose_of",
    "cautious_binary",
    "check_standing_on_floor",
    "database_from_features",
    "detect_relations",
    "group_ground_truth",
    "group_parts",
    "learn_aspects",
    "make_recognizer",
    "model_features",
    "models_for_bench",
    "models_from_folder",
    "office_knowledge",
    "read_views",
    "render_views",
    "roi_hypotheses",
    "roi_points",
    "shift_aspects",
    "single_part",
    "support_plane_from_pose",
    "train_ignorance",
    "training_poses",
    "triangulate_rays",
    "write_views",
]
