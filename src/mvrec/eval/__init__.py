"""Evaluation: metrics, experiment runners that reproduce each paper's evaluation, reports and plots."""

# Same name in two modules: import these from their module: MIN_VISIBLE_FRACTION (ignorance; the package name is featint's)

from mvrec.eval.contact_sheet import (
    write_contact_sheet,
)
from mvrec.eval.cooperative import (
    CooperativeExperiment,
    bench_cooperative,
    misinterpretations,
    plot_cooperative,
    run_cooperative_demo,
    run_cooperative_experiment,
)
from mvrec.eval.demo import (
    run_demo,
    show_folder,
)
from mvrec.eval.featint import (
    MIN_VISIBLE_FRACTION,
    PIPELINES,
    TP_DISTANCE,
    FrameScore,
    bench_featint,
    recognition_rate_v4r,
    run_featint_demo,
    score_frame,
    summarise,
)
from mvrec.eval.ignorance import (
    FN_WEIGHT,
    MIN_VISIBLE_PX,
    VARIANTS,
    SceneCount,
    bench_ignorance,
    count_scene,
    e1,
    e2,
    error_rates,
    match_distance,
    run_ignorance_demo,
    visible_known,
)
from mvrec.eval.odometry import (
    ORIENTATION_TOLERANCE,
    OdometryRun,
    aspect_error,
    bench_odometry,
    run_odometry_demo,
    true_aspect,
)
from mvrec.eval.recognize import (
    RecognizeConfig,
    SceneAnalysis,
    analyse_scene,
    detections_from_result,
    load_scene_cloud,
    recognize_cloud,
    recognize_scene,
    run_recognize,
)

__all__ = [
    "FN_WEIGHT",
    "MIN_VISIBLE_FRACTION",
    "MIN_VISIBLE_PX",
    "ORIENTATION_TOLERANCE",
    "PIPELINES",
    "TP_DISTANCE",
    "VARIANTS",
    "CooperativeExperiment",
    "FrameScore",
    "OdometryRun",
    "RecognizeConfig",
    "SceneAnalysis",
    "SceneCount",
    "analyse_scene",
    "aspect_error",
    "bench_cooperative",
    "bench_featint",
    "bench_ignorance",
    "bench_odometry",
    "count_scene",
    "detections_from_result",
    "e1",
    "e2",
    "error_rates",
    "load_scene_cloud",
    "match_distance",
    "misinterpretations",
    "plot_cooperative",
    "recognition_rate_v4r",
    "recognize_cloud",
    "recognize_scene",
    "run_cooperative_demo",
    "run_cooperative_experiment",
    "run_demo",
    "run_featint_demo",
    "run_ignorance_demo",
    "run_odometry_demo",
    "run_recognize",
    "score_frame",
    "show_folder",
    "summarise",
    "true_aspect",
    "visible_known",
    "write_contact_sheet",
]
