"""Evaluation: metrics, experiment runners that reproduce each paper's evaluation, reports and plots."""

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
from mvrec.eval.odometry import (
    ORIENTATION_TOLERANCE,
    OdometryRun,
    aspect_error,
    bench_odometry,
    run_odometry_demo,
    true_aspect,
)

__all__ = [
    "ORIENTATION_TOLERANCE",
    "CooperativeExperiment",
    "OdometryRun",
    "aspect_error",
    "bench_cooperative",
    "bench_odometry",
    "misinterpretations",
    "plot_cooperative",
    "run_cooperative_demo",
    "run_cooperative_experiment",
    "run_demo",
    "run_odometry_demo",
    "show_folder",
    "true_aspect",
    "write_contact_sheet",
]
