"""Subcommands. Each handler checks its arguments, then calls one library function."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mvrec.errors import ConfigError, InputError

ProgressFn = Callable[[int, int], None]


def _progress(label: str) -> ProgressFn:
    """A progress callback on stderr: ``label: 3/10``.

    On a terminal it redraws one line; in a log (CI, a pipe) it writes a line at each tenth.
    """
    tty = sys.stderr.isatty()
    last = [-1]

    def report(done: int, total: int) -> None:
        if tty:
            end = "\n" if done >= total else ""
            print(f"\r{label}: {done}/{total}", end=end, file=sys.stderr, flush=True)
            return
        tenth = (10 * done) // max(total, 1)
        if tenth != last[0] or done >= total:
            last[0] = tenth
            print(f"{label}: {done}/{total}", file=sys.stderr, flush=True)

    return report


def _whole_number(text: str, least: int, why: str = "", *, most: int | None = None) -> int:
    """``text`` as an integer ≥ ``least`` (and ≤ ``most``, if given), or argparse's error saying
    what was expected."""
    expected = f"≥ {least}" if most is None else f"in {least}..{most}"
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number {expected}{why}, got {text!r}") from None
    if v < least or (most is not None and v > most):
        raise argparse.ArgumentTypeError(f"expected a whole number {expected}{why}, got {v}")
    return v


def _positive_int(text: str) -> int:
    return _whole_number(text, 1)


def _seed(text: str) -> int:
    return _whole_number(text, 0, " (NumPy's seeds)")


def _image_side(text: str) -> int:
    """A ``--width`` / ``--height``: the scenario builders' range
    (:data:`mvrec.sim.scene.IMAGE_SIDE_PX`), said at parse time in terms of the flag."""
    from mvrec.sim.scene import IMAGE_SIDE_PX

    lo, hi = IMAGE_SIDE_PX
    return _whole_number(text, lo, " pixels", most=hi)


def _finite_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text}")
    return v


def _seconds(text: str) -> float:
    """Any number: the range is the reader's to check (``read_tum_sequence``), named by ``_run``."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None


_TUM_FLAGS = {"max_dt": "--max-dt", "max_gap": "--max-gap"}
"""read_sequence's tolerance arguments and the flags of ``mvrec run`` that give them."""

_BOP_UNITS = "BOP fixes its models' units (millimetres, which the reader converts to metres)"
"""Why ``--units`` has no effect on a BOP dataset's models."""


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text}")
    return v


def _write_json(path: str, payload: dict[str, Any]) -> None:
    """Write ``payload`` to ``path``; a failure (a full disk) carries the path, so that ``main``
    names the flag that gave it (``_output_of``)."""
    out = Path(path)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(payload, indent=2) + "\n")
    except OSError as exc:  # a write's OSError has no file name: give it the path, for main's message
        if exc.filename is None:
            exc.filename = path
        raise


FIX_OUTPUT = "choose a place you can write to"
"""How to fix an output that cannot be written, in every message that says so."""


def _probe_file(flag: str, path: Path, what: str = "") -> None:
    """Open ``path`` for appending and close it: whether it can be written, before any work.

    ``os.access`` is no such check: it says yes to root where the file system then refuses
    (``/sys``, ``/proc``, a read-only mount).  Appending does not truncate an existing file; a
    file that was not there is removed again.  ``what`` says how ``path`` comes from ``flag``
    when it is not the flag's value (a file written beside it, the flag's default)."""
    existed = path.exists()
    try:  # O_NONBLOCK: a FIFO without a reader fails instead of blocking
        os.close(os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NONBLOCK, 0o666))
    except OSError as exc:
        named = f"{flag} {path}" if not what else f"{flag}: {what}, {path},"
        raise InputError(f"{named} cannot be written ({exc.strerror or exc}); {FIX_OUTPUT}") from None
    if not existed:
        path.unlink(missing_ok=True)


def _writable_folder(flag: str, folder: Path, of: str | None = None) -> None:
    """Create ``folder`` (and its parents) now and write a file in it, so that a bad place fails
    before the work, not after (a file is created and removed: ``os.access`` says yes to root).
    ``of``: the output file given as ``flag`` whose folder this is (named in the messages)."""
    import tempfile

    named, which = (flag, "the folder") if of is None else (f"{flag} {of}", "its folder")
    existing = next((p for p in (folder, *folder.parents) if p.exists()), None)
    if existing is not None and not existing.is_dir():
        raise InputError(f"{named}: {existing} is a file, not a folder, so it cannot hold the output")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(
            f"{named}: cannot create {which} {folder} ({exc.strerror or exc}); {FIX_OUTPUT}"
        ) from None
    try:
        handle, name = tempfile.mkstemp(prefix=".mvrec-write-check-", dir=folder)
    except OSError as exc:
        raise InputError(
            f"{named}: cannot write in {which} {folder} ({exc.strerror or exc}); {FIX_OUTPUT}"
        ) from None
    os.close(handle)
    os.unlink(name)


def _input_path(flag: str, path: str | None, kind: str, *, must_exist: bool = True) -> None:
    """Check an input argument before any work: it exists (if ``must_exist``) and is a ``kind``
    ("file" or "folder"); a missing path with ``must_exist=False`` is left to the reader's message."""
    if path is None:
        return
    p = Path(path)
    if not p.exists():
        if must_exist:
            raise InputError(f"{flag} {path} is not an existing {kind}")
        return
    if (kind == "folder") != p.is_dir():
        other = "folder" if p.is_dir() else "file"
        raise InputError(f"{flag} {path} is a {other}; give a {kind}")


def _output_file(flag: str, path: str | None, suffix: str = ".json") -> None:
    """Check an output file argument before any work: not a folder, named ``*suffix`` (so that the
    files written beside it, ``.anno`` or ``.png``, can never overwrite it), its folder writable."""
    if path is None:
        return
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{flag} {path} is a folder; give a file name such as {p / ('out' + suffix)}")
    if p.suffix.lower() != suffix:
        raise InputError(
            f"{flag} {path}: expected a file name ending in {suffix}, got "
            + (f"{p.suffix!r}" if p.suffix else "no suffix")
            + f"; e.g. {p.with_suffix(suffix) if p.name else 'out' + suffix}"
        )
    _writable_folder(flag, p.parent, of=path)
    _probe_file(flag, p)


def _min_frames() -> dict[str, tuple[int, str]]:
    """The scenarios of ``mvrec simulate`` that need more than one frame: the least, and why.

    The scenario builders refuse fewer (a test keeps the two in step); the CLI says it first,
    in terms of ``--frames``."""
    from mvrec.sim.featint_scenes import FEATINT_VIEWS

    paper = "the temporal-integration paper's have {}–{}".format(*FEATINT_VIEWS)
    return {
        "cooperative": (2, "the target moves from the first frame to the last"),
        "tabletop_static": (2, f"a multi-view sequence: {paper} views"),
        "tabletop_dynamic": (2, f"views between which objects are moved, removed and added: {paper}"),
    }


def register(sub: Any) -> None:
    """Add every subcommand to the argparse sub-parser collection ``sub``."""
    from mvrec.sim.sequence import SCENARIOS

    p = sub.add_parser("simulate", help="render a simulated RGB-D sequence with ground truth (BOP layout)")
    p.add_argument("--scenario", required=True, choices=sorted(SCENARIOS), help="which world to simulate")
    by_least: dict[int, list[str]] = {}
    for name, (n, _) in _min_frames().items():
        by_least.setdefault(n, []).append(name)
    least = "; ".join(
        f"{n} for " + (f"{', '.join(names[:-1])} and {names[-1]}" if len(names) > 1 else names[0])
        for n, names in by_least.items()
    )
    p.add_argument(
        "--frames",
        type=_positive_int,
        default=10,
        help=f"time steps to render (default 10; at least 1, {least})",
    )
    p.add_argument("--seed", type=_seed, default=0, help="random seed; same seed, same output (default 0)")
    from mvrec.sim.scene import IMAGE_SIDE_PX

    lo, hi = IMAGE_SIDE_PX
    p.add_argument(
        "--width",
        type=_image_side,
        default=None,
        help=f"image width in pixels, {lo}..{hi} (default the scenario's: 640, cooperative 384); the focal "
        "length is in proportion (525 px at 640; cooperative: 400 px at 384), so a smaller image shows the "
        "same view, coarser",
    )
    p.add_argument(
        "--height",
        type=_image_side,
        default=None,
        help=f"image height in pixels, {lo}..{hi} (default the scenario's: 480, cooperative 288); the "
        "principal point is the image "
        "centre, and a height other than 3/4 of the width shows more or less above and below",
    )
    p.add_argument("--out", required=True, help="output folder (created; must be empty or absent)")
    p.set_defaults(handler=_simulate)

    p = sub.add_parser(
        "show", help="write a PNG contact sheet of a BOP dataset folder (RGB, depth, instance masks)"
    )
    p.add_argument(
        "dir",
        help="a BOP dataset folder, as `mvrec simulate` writes (BOP only: Open3D's and TUM's "
        "layouts are read by `mvrec run`)",
    )
    p.add_argument("--out", help="PNG to write (default DIR/contact_sheet.png)")
    p.add_argument("--max-frames", type=_positive_int, default=12, help="frames to show (default 12)")
    p.set_defaults(handler=_show)

    p = sub.add_parser("demo", help="the main job: simulate, recognise, compare; results in out/demo/")
    p.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    p.add_argument("--seed", type=_seed, default=0, help="random seed (default 0)")
    p.set_defaults(handler=_demo)

    p = sub.add_parser("bench", help="measure speed and accuracy; writes JSON (plots beside it)")
    bench = p.add_subparsers(dest="bench", metavar="BENCH", required=True)
    _add_bench(bench, "sim", "render 640×480 RGB-D frames of a table with 10 objects", _bench_sim)
    _add_bench(
        bench,
        "cooperative",
        "cooperative recognition with belief nets: 2 observers, 5 robots × 24 aspects (paper §4)",
        _bench_cooperative,
    )
    _add_bench(
        bench,
        "odometry",
        "odometry HMM viewpoint recognition: 20 objects × 8 views, single view vs HMM (paper §III)",
        _bench_odometry,
    )
    b = _add_bench(
        bench,
        "featint",
        "multi-view RGB-D recognition by accumulated correspondences vs single view (paper §IV)",
        _bench_featint,
    )
    b.add_argument(
        "--models",
        help="folder of model meshes (PLY/OBJ), or of one folder per model, replacing the simulated object set",
    )
    b.add_argument(
        "--units", choices=("m", "mm"), help="units of the --models files (default m); only with --models"
    )
    b = _add_bench(
        bench,
        "ignorance",
        "Dempster–Shafer scene understanding with ignorance: 4 variants, easy/hard offices (paper §5)",
        _bench_ignorance,
    )
    which = b.add_mutually_exclusive_group()
    which.add_argument(
        "--config",
        help="JSON file of the pipeline's settings (IgnoranceConfig.to_json; keys left out keep their "
        'defaults), e.g. {"learning": {"colour_bins": 8}} for the colour test; default: the paper\'s system',
    )
    which.add_argument(
        "--rgbd",
        action="store_true",
        help="the RGB-D front end (IgnoranceConfig.rgbd(): segments from 3-D clusters, down to 50 px, "
        "and a colour test), not the paper's depth-only one",
    )

    p = sub.add_parser(
        "run",
        help="run a multi-view pipeline on a recorded RGB-D sequence (BOP, Open3D or TUM layout)",
        description="Run a multi-view pipeline over a recorded sequence and print, after each step, the "
        "objects found with their world poses, and under it the step's notes (what the view gave, and "
        "why an object may be missing: 'camera ICP failed ... odometry kept'; a note of every step is "
        "said once, before the steps): the feature-correspondence pipelines (pipeline 2: 6-DoF "
        "poses of table-top objects) or the odometry HMM (pipeline 3: objects on a floor, their aspect). "
        "Every pipeline but single_view needs a camera pose per frame (BOP: scene_mvrec.json or "
        "scene_camera.json; Open3D: odometry.log or trajectory.log; TUM: --odometry or groundtruth.txt); "
        "in a frame without one, single_view's poses are in the camera frame, and the step says so.",
    )
    p.add_argument("--sequence", required=True, help="the sequence folder")
    p.add_argument(
        "--models",
        help="folder of model meshes or clouds, or of one folder per model (default: a BOP dataset's "
        "own database models); for a BOP dataset without models/, its BOP models folder "
        "(models_info.json, obj_XXXXXX.ply), read as the dataset's models (in BOP's millimetres; "
        "--units is refused there)",
    )
    p.add_argument(
        "--pipeline",
        choices=("featint", "single_view", "hypothesis_projection", "odometry_hmm", "single_view_vfh"),
        default="featint",
        help="featint: correspondences accumulated over views (the paper's, default); single_view: each "
        "frame alone; hypothesis_projection: earlier hypotheses projected; odometry_hmm: VFH aspects of "
        "objects on the floor, an HMM over the robot's odometry (meshes standing on z = 0, z up; the "
        "first frame must show the floor); single_view_vfh: its single-view baseline",
    )
    p.add_argument(
        "--layout", choices=("auto", "bop", "redwood", "tum"), default="auto", help="default: from the files"
    )
    p.add_argument(
        "--camera",
        help="intrinsics as Open3D's camera JSON: needed for TUM; Open3D's layout defaults to its camera*.json",
    )
    p.add_argument(
        "--odometry", help="TUM: trajectory file (timestamp tx ty tz qx qy qz qw) of the robot's poses"
    )
    p.add_argument(
        "--max-dt",
        type=_seconds,
        metavar="S",
        help="TUM: largest time between a depth and a colour image paired, seconds > 0 (default 0.02)",
    )
    p.add_argument(
        "--max-gap",
        type=_seconds,
        metavar="S",
        help="TUM: no pose is interpolated across a gap in the --odometry or groundtruth.txt "
        "trajectory longer than this, seconds > 0 (default 0.1)",
    )
    p.add_argument(
        "--depth-per-m",
        type=_positive_float,
        metavar="N",
        help="TUM: depth PNG units per metre (default TUM's 5000; 1000 for millimetre PNGs)",
    )
    p.add_argument(
        "--compare",
        action="store_true",
        help="also run the pipeline's single-view baseline (single_view, or single_view_vfh for "
        "odometry_hmm) on the same database and print both (scored, if the sequence has ground truth)",
    )
    p.add_argument(
        "--units",
        choices=("m", "mm"),
        help="units of the --models files (default m); refused where it has no effect: without "
        "--models, and for a BOP dataset's models (its models/, or the BOP models folder given as "
        "--models), which BOP fixes in millimetres",
    )
    p.add_argument(
        "--max-frames",
        type=_positive_int,
        metavar="N",
        help="run on the first N frames only (after reading, in time order; the ground truth and "
        "the scores are those frames'), e.g. a quick try of a long recording (default: all)",
    )
    p.add_argument("--cache", metavar="DIR", help="keep the models' features here for the next run")
    p.add_argument(
        "--json",
        help="write the run as JSON here, in mvrec run's own format (not SceneEstimate.to_dict's, so "
        "SceneEstimate.from_dict does not read it): the database, and per pipeline its steps "
        '({"t", "objects", "notes"}, with ground truth "tp", "fp", "fn"), seconds and score; each object '
        '{"model", "track_id", "pose", "confidence"}, and "aspect_deg" for the VFH pipelines. "pose" is '
        "the 4×4 model-to-world transform (row-major, metres) in the sequence's pose frame: its "
        "odometry's, else its true poses' (the camera's in a frame without a pose); the VFH pipelines "
        "run in that frame levelled by the floor and give their poses back in it. SceneEstimates "
        "come from stepping a recognizer in Python (README: make_recognizer)",
    )
    p.add_argument(
        "--bop-csv",
        metavar="FILE",
        help="BOP datasets only: also write the estimates as a BOP19 results CSV (scene_id, im_id, "
        "obj_id, score, R, t in mm, time) for `mvrec bop-score`: one row per image and estimate, the "
        "pose in that image's camera (each observer's image of a step gets the step's estimates), "
        "score = confidence, time = the step's seconds. With --compare, FILE is the pipeline's and "
        "the baseline's goes beside it named as BOP names results, METHOD_DATASET-SPLIT.csv: METHOD "
        "is the baseline's name with - for _ (single-view, single-view-vfh), DATASET-SPLIT is FILE's "
        "if FILE is so named (featint_ycbv-test.csv), else the dataset folder's name (letters and "
        "digits only) and -test",
    )
    p.set_defaults(handler=_run)

    p = sub.add_parser(
        "bop-score",
        help="score a BOP19 results CSV against a BOP dataset: AR of VSD, MSSD and MSPD (BOP Challenge)",
        description="Score pose estimates in the BOP19 results format (as `mvrec run --bop-csv` writes, "
        "or any BOP method) against the ground truth of a BOP dataset, as the BOP Challenge 2019/2020 "
        "does (mvrec.eval.bop_metrics.score_bop19): the average recall of VSD, MSSD and MSPD over their "
        "thresholds and their mean, AR. Targets are the instances at least 10 % visible "
        "(or test_targets_bop19.json's). Prints AR, AR_VSD, AR_MSSD, AR_MSPD, the mean time per image "
        "and each object's AR.",
    )
    p.add_argument("--dataset", required=True, metavar="DIR", help="the BOP dataset folder (SPLIT/, models/)")
    p.add_argument("--results", required=True, metavar="CSV", help="the BOP19 results CSV to score")
    p.add_argument("--split", default="test", help="the split folder (default test)")
    p.add_argument(
        "--models",
        metavar="DIR",
        help="the BOP models folder to score with (models_info.json, obj_XXXXXX.ply, mm; default the "
        "dataset's models_eval/, else models/)",
    )
    p.add_argument(
        "--objects",
        choices=("database", "all"),
        help="database: only the recognition database's models, which the dataset_info.json of a "
        "dataset mvrec wrote lists (its table and distractors are in scene_gt.json too, and no "
        "recogniser of the database reports them); all: every object of the ground truth, BOP's rule "
        "(default: database where dataset_info.json lists them, else all)",
    )
    p.add_argument(
        "--json",
        metavar="OUT",
        help="write the scores as JSON here, with the keys of the BOP toolkit's scores_bop19.json "
        "(bop19_average_recall, _vsd, _mssd, _mspd, bop19_average_time_per_image) and the recalls per "
        "threshold and per object",
    )
    p.set_defaults(handler=_bop_score)

    p = sub.add_parser("recognize", help="find known objects (model folder) in one scene cloud (PCD/PLY)")
    p.add_argument(
        "--models",
        required=True,
        help="folder of model meshes or clouds (.ply, .obj, .pcd), named by file; or of one folder per "
        "model (YCB, V4R), named by folder",
    )
    p.add_argument("--scene", required=True, help="scene point cloud (.pcd or .ply)")
    p.add_argument(
        "--units",
        choices=("m", "mm"),
        default="m",
        help="units of the model files, and of the scene file unless --scene-units (default m)",
    )
    p.add_argument(
        "--scene-units",
        choices=("m", "mm"),
        help="units of the scene file when they are not the models' (default: --units), e.g. "
        "millimetre meshes (--units mm) and a Kinect cloud in metres (--scene-units m)",
    )
    p.add_argument(
        "--viewpoint",
        nargs=3,
        type=_finite_float,
        metavar=("X", "Y", "Z"),
        help="sensor position in the scene's frame (scene units), towards which scene normals are "
        "turned; default: the PCD file's VIEWPOINT, else the origin (wrong for registered laser scans)",
    )
    p.add_argument(
        "--min-confidence",
        type=float,
        default=0.0,
        metavar="C",
        help="report only detections whose confidence (verification fitness, 0..1) is at least C "
        "(default 0: all that verification accepts)",
    )
    p.add_argument("--json", help="write the detections as JSON here (a V4R .anno file goes beside it)")
    p.add_argument(
        "--cache",
        metavar="DIR",
        help="keep the models' features in this folder, so that the next scene with the same models "
        "and settings skips their training (default: train every time)",
    )
    scale = p.add_argument_group(
        "feature scale",
        "The defaults are V4R's, made for objects of 10-30 cm seen by a Kinect. For smaller "
        "objects or finer scans scale them down; all in --units. The Stanford bunny (15 cm, "
        "laser scans) needs --keypoint-spacing 0.01 --support-radius 0.03 --resolution 0.003 "
        "--normal-radius 0.009 --min-cluster 5 (and --viewpoint 0 0 1).",
    )
    scale.add_argument(
        "--keypoint-spacing",
        type=_positive_float,
        metavar="D",
        help="voxel side of the uniform keypoint sampling (default 0.02 m)",
    )
    scale.add_argument(
        "--support-radius",
        type=_positive_float,
        metavar="R",
        help="radius of the SHOT descriptor support (default 0.04 m)",
    )
    scale.add_argument(
        "--resolution",
        type=_positive_float,
        metavar="D",
        help="voxel side of the dense clouds that descriptors and verification use (default 0.005 m)",
    )
    scale.add_argument(
        "--normal-radius",
        type=_positive_float,
        metavar="R",
        help="neighbourhood of the normals of unorganised clouds (default 0.015 m, 3 x the default "
        "resolution; not scaled with --resolution: give both)",
    )
    scale.add_argument(
        "--min-cluster",
        type=_positive_int,
        metavar="N",
        help="fewest geometrically consistent correspondences that make a hypothesis "
        "(default 7, the paper's; 5 for small objects, as the paper's Willow setting)",
    )
    p.set_defaults(handler=_recognize)


def _add_bench(bench: Any, name: str, help_text: str, handler: Callable[[argparse.Namespace], int]) -> Any:
    """One ``mvrec bench NAME [--quick] [--seed S] --json FILE`` subcommand; returns its parser."""
    b = bench.add_parser(name, help=help_text)
    b.add_argument("--quick", action="store_true", help="a small, fast run (what the tests use)")
    b.add_argument("--seed", type=_seed, default=0, help="random seed (default 0)")
    b.add_argument("--json", required=True, help="where to write the figures; plots go beside it")

    def checked(args: argparse.Namespace) -> int:
        _output_file("--json", args.json)
        return handler(args)

    b.set_defaults(handler=checked)
    return b


def _simulate(args: argparse.Namespace) -> int:
    from mvrec.sim.sequence import run_simulate

    least, why = _min_frames().get(args.scenario, (1, ""))
    if args.frames < least:
        raise InputError(
            f"--frames must be ≥ {least} for --scenario {args.scenario} ({why}); got {args.frames}"
        )
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} is a file; give a folder (created; it must be empty or absent)")
    if out.exists() and any(out.iterdir()):
        raise InputError(
            f"--out {out} exists and is not an empty folder; choose a new folder or delete it first"
        )
    created = not out.exists()
    _writable_folder("--out", out)
    try:
        path = run_simulate(
            args.scenario,
            frames=args.frames,
            seed=args.seed,
            out=out,
            progress=_progress("simulate"),
            width=args.width,
            height=args.height,
        )
    except BaseException:
        if created and out.is_dir() and not any(out.iterdir()):
            out.rmdir()  # refused before anything was written (e.g. --frames): leave no empty folder
        raise
    print(f"wrote {path}")
    return 0


def _show(args: argparse.Namespace) -> int:
    from mvrec.eval.demo import show_folder
    from mvrec.eval.run_sequence import detect_layout

    _output_file("--out", args.out, ".png")
    try:
        layout = detect_layout(args.dir)
    except InputError:  # no layout at all: read_bop_dataset's message says what a BOP folder holds
        layout = "bop"
    if layout != "bop":
        name = {"redwood": "Open3D (Redwood)", "tum": "TUM RGB-D"}[layout]
        raise InputError(
            f"{args.dir} is a recording in the {name} layout, and show reads BOP datasets only (as "
            f"`mvrec simulate` writes); `mvrec run --sequence {args.dir}` reads this one"
        )
    if args.out is None and Path(args.dir).is_dir():  # the default, in the dataset's folder
        _probe_file(
            "--out", Path(args.dir) / "contact_sheet.png", "not given, so the default DIR/contact_sheet.png"
        )
    path = show_folder(args.dir, out=args.out, max_frames=args.max_frames)
    print(f"wrote {path}")
    return 0


def _demo(args: argparse.Namespace) -> int:
    from mvrec.eval.demo import run_demo

    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise InputError(f"--out {args.out} is a file; give a folder (default out/demo)")
    _writable_folder("--out", Path(args.out))
    report = run_demo(args.out, seed=args.seed, progress=_progress("demo"))
    print(report)
    return 0


def _bench_sim(args: argparse.Namespace) -> int:
    from mvrec.sim.bench import bench_render

    figures = bench_render(quick=args.quick, rng=args.seed, progress=_progress("bench sim"))
    _write_json(args.json, figures)
    print(json.dumps(figures, indent=2))
    return 0


def _bench_cooperative(args: argparse.Namespace) -> int:
    from mvrec.eval.cooperative import bench_cooperative

    figures = bench_cooperative(
        quick=args.quick, seed=args.seed, json_path=args.json, progress=_progress("bench cooperative")
    )
    print(json.dumps(figures, indent=2))
    print(f"wrote {args.json} and {Path(args.json).with_suffix('.png')}")
    return 0


def _bench_odometry(args: argparse.Namespace) -> int:
    from mvrec.eval.odometry import bench_odometry

    figures = bench_odometry(
        quick=args.quick, rng=args.seed, out_dir=Path(args.json).parent, progress=_progress("bench odometry")
    )
    _write_json(args.json, figures)
    print(json.dumps({k: figures[k] for k in ("full_circle", "multi", "ms_per_frame_median")}, indent=2))
    print(f"wrote {args.json} and {', '.join(figures['plots'])}")
    return 0


def _bench_featint(args: argparse.Namespace) -> int:
    from mvrec.eval.featint import bench_featint

    if args.models is not None and not Path(args.models).is_dir():
        raise InputError(f"--models {args.models} is not a folder; give a folder of PLY/OBJ meshes")
    if args.units is not None and args.models is None:
        raise InputError(
            "--units is the unit of the --models files, and no --models was given; the simulated "
            "objects are in metres: drop --units"
        )
    figures = bench_featint(
        quick=args.quick,
        seed=args.seed,
        models_dir=args.models,
        json_path=args.json,
        units=args.units or "m",
        progress=_progress("bench featint"),
    )
    print(json.dumps(figures, indent=2))
    print(f"wrote {args.json}")
    return 0


def _bench_ignorance(args: argparse.Namespace) -> int:
    from mvrec.eval.ignorance import bench_ignorance
    from mvrec.pipelines.ignorance import IgnoranceConfig

    config = None
    if args.rgbd:
        config = IgnoranceConfig.rgbd()
    elif args.config is not None:
        path = Path(args.config)
        if not path.is_file():
            raise InputError(
                f"--config {path}: no such file; give a JSON file of IgnoranceConfig settings "
                '(e.g. {"learning": {"colour_bins": 8}})'
            )
        try:
            config = IgnoranceConfig.from_json(path.read_text(encoding="utf-8"))
        except InputError as exc:  # ConfigError, or a value a config's own checks refuse
            raise ConfigError(f"--config {path}: {exc}") from None
    figures = bench_ignorance(
        quick=args.quick,
        seed=args.seed,
        json_path=args.json,
        progress=_progress("bench ignorance"),
        config=config,
    )
    print(json.dumps(figures, indent=2))
    print(f"wrote {args.json}")
    return 0


def _tum_max_gap(given: float | None) -> float:
    """The pose-gap tolerance a TUM sequence was read with: ``--max-gap``, else the reader's default."""
    if given is not None:
        return given
    import inspect

    from mvrec.data import read_tum_sequence

    return float(inspect.signature(read_tum_sequence).parameters["max_gap"].default)


def _bop_models_of(sequence: str, models: str | None) -> str | None:
    """The ``models_dir`` to read a BOP dataset with: ``models`` (``--models``) if the dataset has
    no ``models/models_info.json`` of its own, else None (``--models`` then replaces its models
    as a folder of meshes or clouds, read in ``--units``).

    Whether ``models`` is a BOP models folder, and what to do if the dataset has no models and
    none is given, is :func:`mvrec.data.read_bop_dataset`'s to say: one check, one message."""
    return None if (Path(sequence) / "models" / "models_info.json").is_file() else models


MAX_STEP_NOTES = 8
"""Most notes ``mvrec run`` prints under a step (the JSON has them all)."""


def _step_notes(steps: list[dict[str, Any]]) -> tuple[list[str], list[list[str]]]:
    """The notes of a run's steps as ``mvrec run`` prints them: those at every step of a run of
    several (``model 'x' has no colour``), said once; and each step's others, in its order
    (why an object is missing there: ``camera ICP failed``, the keypoints the view gave)."""
    if len(steps) < 2:
        return [], [list(step["notes"]) for step in steps]
    every = [n for n in dict.fromkeys(steps[0]["notes"]) if all(n in step["notes"] for step in steps)]
    return every, [[n for n in step["notes"] if n not in every] for step in steps]


def _run(args: argparse.Namespace) -> int:
    from mvrec.data.rgbd_formats import ToleranceError
    from mvrec.eval.run_sequence import BASELINES, detect_layout, first_frames, read_sequence, run_sequence
    from mvrec.pipelines.feature_database import models_from_folder

    _input_path("--sequence", args.sequence, "folder", must_exist=False)  # detect_layout names it
    _input_path("--models", args.models, "folder", must_exist=False)  # models_from_folder names it
    _input_path("--camera", args.camera, "file")
    _input_path("--odometry", args.odometry, "file")
    _output_file("--json", args.json)
    _output_file("--bop-csv", args.bop_csv, ".csv")
    if args.cache is not None:
        _writable_folder("--cache", Path(args.cache))
    if args.compare and args.pipeline not in BASELINES:
        raise InputError(
            f"--compare runs a pipeline's single-view baseline beside it, and {args.pipeline} is itself "
            f"a baseline; drop --compare, or choose --pipeline {' or '.join(sorted(BASELINES))}"
        )
    if args.units is not None and args.models is None:
        raise InputError(
            "--units is the unit of the --models files, and no --models was given: drop --units (a BOP "
            f"dataset's own models need none: {_BOP_UNITS})"
        )
    layout = detect_layout(args.sequence) if args.layout == "auto" else args.layout
    if layout != "bop" and args.bop_csv is not None:
        raise InputError(
            f"--bop-csv {args.bop_csv}: a BOP19 results file names each image by its BOP scene_id and "
            f"im_id, and {args.sequence} is a {layout} sequence, which has none (and no BOP ground truth "
            "that `mvrec bop-score` could score it against); drop --bop-csv (--json writes the run)"
        )
    names = [args.pipeline] + (
        [BASELINES[args.pipeline]] if args.compare and args.pipeline in BASELINES else []
    )
    csv_paths = _bop_csv_paths(args.bop_csv, names, args.sequence)  # the baseline's probed too
    if layout == "tum" and args.camera is None:
        raise InputError(
            f"--camera is needed: {args.sequence} is a TUM sequence, and TUM's layout holds no intrinsics"
        )
    if layout != "tum" and args.odometry is not None:
        raise InputError(
            f"--odometry is for TUM sequences; {args.sequence} is a {layout} sequence with its own poses"
        )
    paired, own_units = (
        "whose frames and poses are paired in its own files",
        "whose files fix their depth units",
    )
    for flag, value, why in (
        ("--max-dt", args.max_dt, paired),
        ("--max-gap", args.max_gap, paired),
        ("--depth-per-m", args.depth_per_m, own_units),
    ):
        if layout != "tum" and value is not None:
            raise InputError(f"{flag} is for TUM sequences; {args.sequence} is a {layout} sequence, {why}")
    if layout == "bop" and args.camera is not None:
        raise InputError(
            f"--camera is not used: {args.sequence} is a BOP dataset, which holds its intrinsics"
        )
    bop_models = _bop_models_of(args.sequence, args.models) if layout == "bop" else None
    if bop_models is not None and args.units is not None:
        raise InputError(
            f"--units {args.units} does not apply: --models {bop_models} is read as the BOP dataset's "
            f"models folder (the dataset has no models/ of its own), and {_BOP_UNITS}; drop --units"
        )
    try:
        sequence, shipped = read_sequence(
            args.sequence,
            layout=layout,
            camera=args.camera,
            odometry=args.odometry,
            max_dt=args.max_dt,
            max_gap=args.max_gap,
            depth_per_m=args.depth_per_m,
            models_dir=bop_models,
        )
    except ToleranceError as exc:  # the reader owns the tolerances' range; the user gave them as flags
        given_as = _TUM_FLAGS.get(exc.parameter)
        if given_as is None:
            raise
        raise InputError(exc.message(given_as)) from None
    counted = f"{len(sequence)} frames"
    if args.max_frames is not None and args.max_frames < len(sequence):
        counted = f"the first {args.max_frames} of {len(sequence)} frames (--max-frames)"
        sequence = first_frames(sequence, args.max_frames)  # before the pose checks: only these need one
    no_pose = [f for f in sequence.frames if f.T_odom_cam is None and f.T_world_cam is None]
    if no_pose and args.pipeline != "single_view":  # fail before the database is trained
        how = {
            "tum": "--odometry (poses are not interpolated outside the file or across gaps over "
            f"{_tum_max_gap(args.max_gap):g} s; --max-gap sets it)",
            "redwood": "odometry.log or trajectory.log in the folder",
            "bop": "scene_mvrec.json's odometry or scene_camera.json's cam_R_w2c / cam_t_w2c",
        }[layout]
        raise InputError(
            f"{len(no_pose)} of {len(sequence)} frames have no camera pose (the first at t={no_pose[0].t:g} s), "
            f"and the {args.pipeline} pipeline needs one per frame: give {how}"
            + (", or use --pipeline single_view" if BASELINES.get(args.pipeline) == "single_view" else "")
        )
    no_odom = [f for f in sequence.frames if f.T_odom_cam is None]
    if args.pipeline != "single_view" and 0 < len(no_odom) < len(sequence):
        # the pipelines would take the ground-truth pose there: another reference frame
        how = {
            "tum": "an --odometry file that covers every frame",
            "redwood": "odometry.log with one pose per frame",
            "bop": "scene_mvrec.json's odometry for every image",
        }[layout]
        raise InputError(
            f"{len(no_odom)} of {len(sequence)} frames have no odometry pose (the first at t={no_odom[0].t:g} s) "
            f"but the others do; the {args.pipeline} pipeline would take the ground-truth pose for those, "
            f"which is in another reference frame. Give {how}, or no odometry at all to run on the "
            "ground-truth poses"
        )
    if bop_models is not None:  # the dataset's models, read by read_bop_dataset in BOP's mm
        models: Any = shipped
    elif args.models is not None:
        models = models_from_folder(args.models, units=args.units or "m")
    elif shipped:
        models = shipped
    else:
        raise InputError("--models is needed: this sequence ships no models (only a BOP dataset does)")
    bop = None
    if csv_paths:
        from mvrec.eval.run_sequence import bop19_output

        bop = bop19_output(args.sequence, sequence, csv_paths, models_dir=bop_models)
        no_id = [m.name for m in models if m.name not in bop.obj_ids]
        if no_id:
            raise InputError(
                f"--bop-csv {args.bop_csv}: the models {', '.join(no_id)} (--models) are not the dataset's "
                f"({', '.join(bop.obj_ids)}), so they have no BOP obj_id for the rows; name the files as "
                "the dataset's models, or drop --models to run its own"
            )
    result = run_sequence(
        sequence, models, pipelines=names, cache_dir=args.cache, progress=_progress("run"), bop_csv=bop
    )
    if "database" in result:
        print(f"{counted}, database: {', '.join(result['database']['models'])}")
        if result["database"]["no_keypoints"]:
            print(
                "note: models without keypoints (not recognised): "
                + ", ".join(result["database"]["no_keypoints"])
            )
    if "aspect_database" in result:
        a = result["aspect_database"]
        print(
            f"{counted}, aspect database: {', '.join(a['models'])} ({a['views']} views, "
            f"rendered from {a['camera_height']:.2f} m, tilted {a['camera_tilt_deg']:.1f}° down: the "
            "first frame's floor)"
        )
        if a["left_out"]:
            print(
                "note: models left out (a view of them from the aspect database's fixed 1.5 m, the "
                "paper's learning distance, not the scene's, holds too few points for the "
                f"segmentation; not recognised): {', '.join(a['left_out'])}"
            )
        if a["frame_tilt_deg"] > 5.0:
            print(
                f"note: the poses' z is {a['frame_tilt_deg']:.0f}° from the floor's up; the VFH pipelines ran "
                "in the levelled frame, and the poses below are in the sequence's own"
            )
    # single_view takes frames without a pose: its poses there are the camera's, not the world's
    posed = [
        all(f.T_odom_cam is not None or f.T_world_cam is not None for f in fs) for _, fs in sequence.steps()
    ]
    if not all(posed):
        print(
            f"note: {len(no_pose)} of {len(sequence)} frames have no camera pose: the poses found in "
            "them are in the camera frame (x right, y down, z forward), not the world's; the steps "
            "say 'camera frame'"
        )
    main = result["runs"][args.pipeline]
    every, notes = _step_notes(main["steps"])
    for note in every:
        print(f"note (at every step): {note}")
    for step, has_pose, own in zip(main["steps"], posed, notes, strict=True):
        where = "; ".join(
            f"{o['model']} #{o['track_id']} {o['confidence']:.2f} at "
            + " ".join(f"{row[3]:.3f}" for row in o["pose"][:3])
            + ("" if o.get("aspect_deg") is None else f", aspect {o['aspect_deg']:.0f}°")
            for o in step["objects"]
        )
        frame = "" if has_pose else " (camera frame)"
        print(f"t={step['t']:.3f} s{frame}: {where or 'no known object'}")
        for note in own[:MAX_STEP_NOTES]:
            print(f"  - {note}")
        if len(own) > MAX_STEP_NOTES:
            print(f"  - and {len(own) - MAX_STEP_NOTES} more notes (--json lists them all)")
    for name, run in result["runs"].items():
        s = run["score"]
        mean = sum(len(st["objects"]) for st in run["steps"]) / len(run["steps"])
        line = (
            f"{name}: {mean:.1f} objects per step, {1e3 * run['seconds'] / len(run['steps']):.0f} ms per step"
        )
        if s is not None:  # ground truth: the featint bench's scores, averaged over steps
            line += "; " + ", ".join(
                f"{label} {'n/a' if s[key] is None else f'{s[key]:.3f}'}"
                for label, key in (
                    ("precision", "precision"),
                    ("recall", "recall"),
                    ("f-score", "f_score"),
                    ("pose within 30°", "pose_recall"),
                    ("aspect within 22.5°", "orientation_recall"),
                )
                if key in s
            )
        print(line)
    if "score_note" in result:
        print(f"note: {result['score_note']}")
    if args.json is not None:
        _write_json(args.json, result)
        print(f"wrote {args.json}")
    for name, path in csv_paths.items():
        print(
            f"wrote {path} ({name}'s estimates, BOP19; `mvrec bop-score --dataset {args.sequence} "
            f"--results {path}` scores them)"
        )
    return 0


BOP_SPLIT = "test"
"""The split ``mvrec run`` reads a BOP dataset from (:func:`mvrec.data.read_bop_dataset`'s default)."""


def _bop_method(pipeline: str) -> str:
    """A pipeline's name as a BOP method name, which holds no ``_`` (it separates the file name's parts)."""
    return pipeline.replace("_", "-")


def _bop_csv_paths(given: str | None, names: list[str], sequence: str) -> dict[str, Path]:
    """Pipeline → the BOP19 CSV ``mvrec run --bop-csv`` writes for it, each probed for writing.

    The first pipeline's is ``given``; a baseline's (``--compare``) is beside it, named as BOP
    names results, ``METHOD_DATASET-SPLIT.csv``: the method is the baseline's name
    (:func:`_bop_method`), ``DATASET-SPLIT`` the given file's if it is named so, else the
    dataset folder's name (its letters and digits) and ``-test``."""
    if given is None:
        return {}
    import re

    first = Path(given)
    out = {names[0]: first}
    m = re.fullmatch(r"[^_]+_([^_]+-[^_]+)", first.stem)
    if m is not None:
        rest = m.group(1)
    else:
        dataset = re.sub(r"[^A-Za-z0-9]", "", Path(os.path.abspath(sequence)).name) or "dataset"
        rest = f"{dataset}-{BOP_SPLIT}"
    for name in names[1:]:
        beside = first.with_name(f"{_bop_method(name)}_{rest}.csv")
        if os.path.abspath(beside) == os.path.abspath(first):
            raise InputError(
                f"--bop-csv {given} is the name the baseline {name}'s CSV takes beside it; name it for "
                f"{names[0]}, e.g. {first.with_name(f'{_bop_method(names[0])}_{rest}.csv')}"
            )
        _probe_file("--bop-csv", beside, f"the {name} baseline's CSV written beside it")
        out[name] = beside
    return out


def _bop_score(args: argparse.Namespace) -> int:
    from mvrec.data.bop import read_bop_database, read_bop_obj_ids
    from mvrec.eval.bop_metrics import score_bop19

    _input_path("--dataset", args.dataset, "folder")
    _input_path("--results", args.results, "file")
    _input_path("--models", args.models, "folder")
    _output_file("--json", args.json)
    root = Path(args.dataset)
    if not (root / args.split).is_dir():
        splits = sorted(d.name for d in root.iterdir() if d.is_dir() and not d.name.startswith("models"))
        raise InputError(
            f"--split {args.split}: the dataset has no folder {root / args.split} (its folders: "
            f"{', '.join(splits) or 'none'}); give the split's folder name"
        )
    if args.models is not None:
        mdir = Path(args.models)
        if not (mdir / "models_info.json").is_file():
            raise InputError(
                f"--models {args.models} holds no models_info.json; give a BOP models folder "
                "(models_info.json, obj_XXXXXX.ply, in mm)"
            )
    else:
        mdir = root / "models_eval" if (root / "models_eval").is_dir() else root / "models"
        if not (mdir / "models_info.json").is_file():
            raise InputError(
                f"--dataset {args.dataset}: {mdir / 'models_info.json'} not found, and the models are "
                "needed to score; give the dataset's BOP models folder as --models (BOP ships them "
                "apart, e.g. ycbv_models.zip)"
            )
    own = root / "models"
    names = read_bop_obj_ids(own if (own / "models_info.json").is_file() else mdir)
    database = read_bop_database(root)
    objects = args.objects or ("database" if database else "all")
    obj_ids = None
    if objects == "database":
        if not database:
            raise InputError(
                f"--objects database: {root / 'dataset_info.json'}, which a dataset mvrec wrote has, "
                + ("lists no database model" if database is not None else "is not there")
                + "; give --objects all to score every object"
            )
        unnamed = [n for n in database if n not in names]
        if unnamed:
            raise InputError(
                f"--objects database: the database models {', '.join(unnamed)} of "
                f"{root / 'dataset_info.json'} are not among the models' names ({', '.join(names)}); "
                "give --objects all, or the models folder mvrec wrote with the dataset"
            )
        obj_ids = [names[n] for n in database]
        chosen = f"objects: the database's ({', '.join(database)}; dataset_info.json)"
    else:
        chosen = f"objects: all {len(names)} of the models" + (
            " (the table and distractors too, which no recogniser of the database reports)"
            if database
            else ""
        )
    scores = score_bop19(
        root,
        args.results,
        split=args.split,
        models_dir=mdir,  # resolved above (models_eval/, else models/), as score_bop19 would
        obj_ids=obj_ids,
        out=args.json,
        progress=_progress("bop-score"),
    )
    t = scores["bop19_average_time_per_image"]
    print(chosen)
    print(
        f"targets: {scores['targets']} in {scores['images']} images; estimates: {scores['estimates']}, "
        f"{scores['estimates_scored']} scored (per image and object, as many as it has targets)"
    )
    for label, key in (
        ("AR", "bop19_average_recall"),
        ("AR_VSD", "bop19_average_recall_vsd"),
        ("AR_MSSD", "bop19_average_recall_mssd"),
        ("AR_MSPD", "bop19_average_recall_mspd"),
    ):
        print(f"{label:<8} {scores[key]:.3f}")
    unknown = "unknown (no estimate)" if not scores["estimates"] else "unknown (a row's time is -1)"
    print("mean time per image " + (f"{t:.3f} s" if t >= 0 else unknown))
    by_id = {v: k for k, v in names.items()}
    rows = [(o, by_id.get(int(o), ""), s) for o, s in scores["per_object"].items()]
    width = max([4, *(len(n) for _, n, _ in rows)])
    print(
        f"{'obj_id':>6}  {'name':<{width}}  {'targets':>7}  {'AR_VSD':>6}  {'AR_MSSD':>7}  {'AR_MSPD':>7}  {'AR':>5}"
    )
    for o, name, s in rows:
        print(
            f"{o:>6}  {name:<{width}}  {s['targets']:>7}  {s['ar_vsd']:>6.3f}  {s['ar_mssd']:>7.3f}  "
            f"{s['ar_mspd']:>7.3f}  {s['ar']:>5.3f}"
        )
    if args.json is not None:
        print(f"wrote {args.json}")
    return 0


MAX_FEATURE_SIZE = 0.5
"""Largest keypoint spacing, support radius, resolution or normal radius ``recognize`` takes (m)."""


def _scaled(config: Any, args: argparse.Namespace) -> Any:
    """``config`` with the feature-scale flags of ``mvrec recognize`` applied (given in --units)."""
    from dataclasses import replace

    to_m = 1e-3 if args.units == "mm" else 1.0
    front: dict[str, float] = {}
    for flag, field in (
        ("keypoint_spacing", "uniform_leaf"),
        ("support_radius", "support_radius"),
        ("resolution", "cloud_resolution"),
        ("normal_radius", "normal_radius"),
    ):
        if getattr(args, flag) is not None:
            front[field] = getattr(args, flag) * to_m
            if front[field] > MAX_FEATURE_SIZE:
                raise InputError(
                    f"--{flag.replace('_', '-')} {getattr(args, flag):g} is {front[field]:g} m, above the "
                    f"{MAX_FEATURE_SIZE:g} m of any object feature (defaults: 5–40 mm); give it in "
                    f"--units ({args.units})"
                    + ("; for millimetres, add --units mm" if args.units == "m" else "")
                )
    rec = config.recognition
    if args.resolution is not None:  # verification works on the same grid as the descriptors
        rec = replace(rec, verification=replace(rec.verification, resolution=args.resolution * to_m))
    if args.min_cluster is not None:
        try:
            rec = replace(rec, grouping=replace(rec.grouping, min_cluster_size=args.min_cluster))
        except ConfigError as exc:
            raise InputError(f"--min-cluster: {exc}") from None
    return replace(config, front_end=replace(config.front_end, **front), recognition=rec)


def _recognize(args: argparse.Namespace) -> int:
    from mvrec.eval.recognize import RecognizeConfig, run_recognize

    try:
        config = RecognizeConfig(min_confidence=args.min_confidence)
    except ConfigError as exc:  # the config owns the bound; the user gave it as a flag
        raise InputError(f"--min-confidence (a verification fitness): {exc}") from None
    config = _scaled(config, args)
    _input_path("--models", args.models, "folder")
    _input_path("--scene", args.scene, "file")
    _output_file("--json", args.json)
    if args.cache is not None:
        _writable_folder("--cache", Path(args.cache))
    anno = None if args.json is None else str(Path(args.json).with_suffix(".anno"))
    if anno is not None:
        _probe_file("--json", Path(anno), "the V4R .anno written beside the JSON")
    scene_units = args.units if args.scene_units is None else args.scene_units
    viewpoint = None
    if args.viewpoint is not None:
        viewpoint = tuple(v / 1000.0 if scene_units == "mm" else v for v in args.viewpoint)
    result = run_recognize(
        args.models,
        args.scene,
        units=args.units,
        scene_units=scene_units,
        json_out=args.json,
        anno_out=anno,
        progress=_progress("recognize"),
        viewpoint=viewpoint,
        config=config,
        cache_dir=args.cache,
    )
    loaded = sorted([*result["models"]["built"], *result["models"]["cached"]])
    print(f"models: {', '.join(loaded)}")
    if result["models"]["cached"]:
        print(f"models from the cache: {', '.join(result['models']['cached'])}")
    for note in result.get("notes", ()):
        print(f"note: {note}")
    detections = result["detections"]
    if not detections:
        print("no known object found")
    for d in detections:
        pose = "\n    ".join(" ".join(f"{v: .4f}" for v in row) for row in d["pose"])
        print(f"{d['model']}  confidence {d['confidence']:.3f}  pose (model to scene, metres):\n    {pose}")
    if args.json is not None:
        print(f"wrote {args.json} and {anno}")
    return 0
