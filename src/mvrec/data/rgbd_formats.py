"""Readers for the common RGB-D sample encodings: depth images, trajectories and intrinsics.

Depth readers return float32 metres with 0 = no data (DESIGN §3):

- :func:`read_depth_tum`: 16-bit PNG, ``d / 5000`` (TUM RGB-D benchmark).
- :func:`read_depth_sun`: 16-bit PNG whose bits are rotated, ``((d >> 3) | (d << 13)) / 1000``
  (SUN RGB-D, as Open3D decodes it).
- :func:`read_depth_nyu`: binary PGM (P5, maxval 65535) of raw 11-bit Kinect disparity,
  ``351.3 / (1092.5 − raw)`` metres, invalid where that is ≤ 0 (raw 2047 = no data).  The PGM
  standard says big-endian, but Open3D's NYU sample stores its samples little-endian (read
  big-endian, 97 % exceed 2047 and the median depth is 1.1 m; little-endian gives 3.3 m), so
  the byte order is chosen by the 11-bit range.

Millimetre PNGs (Redwood, BOP) are read by :func:`mvrec.data.images.read_depth_png`.  Pillow is
not a dependency, so the small PPM/PGM parser :func:`read_pnm` is written here (it also reads
NYU's P6 colour image as RGB); PNG and TIFF depth go through OpenCV.  Trajectories: :func:`read_redwood_log` / :func:`write_redwood_log`
(the ``trajectory.log`` format).  A whole recorded sequence in the Redwood / Open3D layout
(``color/``, ``depth/``, camera JSON, ``.log`` poses): :func:`read_redwood_sequence`; in the
TUM RGB-D benchmark's (``rgb.txt``, ``depth.txt``, ``groundtruth.txt``, time-stamped):
:func:`read_tum_sequence` (depth at TUM's 5000 per metre unless ``depth_per_m`` says otherwise; a
median depth under 0.5 m warns that the PNGs may be millimetres), with :func:`read_tum_trajectory`
for its pose files.  Intrinsics: :func:`read_camera_json` (Open3D's
``PinholeCameraIntrinsic`` JSON, column-major ``intrinsic_matrix``) and
:func:`read_pcl_calib_xml` (PCL grabber calibration).
"""

from __future__ import annotations

import json
import math
import os
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mvrec._checks import check_array, json_object
from mvrec._typing import DepthImage, FloatArray, Transform
from mvrec.errors import DepthScaleWarning, InputError
from mvrec.geometry.camera import CameraIntrinsics

if TYPE_CHECKING:
    from mvrec.data.frame import Sequence as FrameSequence

__all__ = [
    "ToleranceError",
    "read_camera_json",
    "read_depth_nyu",
    "read_depth_sun",
    "read_depth_tum",
    "read_pcl_calib_xml",
    "read_pnm",
    "read_redwood_log",
    "read_redwood_sequence",
    "read_rgbd_match",
    "read_tum_sequence",
    "read_tum_trajectory",
    "write_redwood_log",
]

_COLOUR_SUFFIXES = (".jpg", ".jpeg", ".png")

#: TUM RGB-D depth PNGs: stored units per metre.
TUM_DEPTH_PER_M = 5000.0

#: Metres: a TUM sequence read at TUM's 5000 per metre whose first frames' median depth is
#: below this warns (:class:`~mvrec.errors.DepthScaleWarning`) that the PNGs may be millimetres.
#: TUM's Kinect and Xtion see from about 0.5 m; the real recordings in the project's data have
#: medians of 0.72–3.3 m (mOSD table tops 0.72–0.84, PCL's Kinect frames 0.88–2.6, TUM 2.4,
#: SUN 2.7, NYU 3.3), which in millimetres read at 5000 per metre would be 0.14–0.65 m.
TUM_NEAREST_MEDIAN_M = 0.5

#: How many of a TUM sequence's first frames the median depth is taken over.
_SCALE_CHECK_FRAMES = 10

#: Raw NYU (Kinect v1) disparity → depth: ``depth = NYU_DEPTH_A / (NYU_DEPTH_B − raw)`` metres.
NYU_DEPTH_A = 351.3
NYU_DEPTH_B = 1092.5


class ToleranceError(InputError):
    """A time tolerance of :func:`read_tum_sequence` (``max_dt``, ``max_gap``) that is not a positive
    number of seconds.

    ``parameter`` names the argument and ``value`` is what came; :meth:`message` says the same
    with another name for the argument, so a front end names its own (``mvrec run --max-dt``)
    without editing this message.
    """

    def __init__(self, parameter: str, value: object) -> None:
        self.parameter = parameter
        self.value = value
        super().__init__(self.message(parameter), source=parameter)

    def __reduce__(self) -> tuple[type[ToleranceError], tuple[str, object]]:
        return type(self), (self.parameter, self.value)

    def message(self, name: str) -> str:
        """The message, the argument called ``name``."""
        return f"{name} must be a positive number of seconds; got {self.value!r}"


def _is_positive_number(value: object) -> bool:
    """Whether ``value`` is a finite int or float > 0 (not a bool: True would be 1 s, or 1 per metre)."""
    return bool(
        not isinstance(value, bool)
        and isinstance(value, int | float | np.integer | np.floating)
        and math.isfinite(value)
        and value > 0
    )


def _read_text(path: str | os.PathLike[str], what: str) -> str:
    """A text file's content, or an InputError naming the file and ``what`` it should be."""
    try:
        return Path(path).read_text(encoding="utf-8-sig")  # a BOM (Windows editors) is dropped
    except OSError as exc:
        raise InputError(
            f"cannot read the {what} ({exc.strerror}); check the path.", source=str(path)
        ) from None
    except UnicodeDecodeError as exc:
        raise InputError(
            f"the {what} is not UTF-8 text (byte {exc.start}: {exc.reason}); save it as UTF-8 or ASCII.",
            source=str(path),
        ) from None


def _data_lines(text: str) -> Iterator[tuple[int, list[str], str]]:
    """(line number, tokens, line) of each line that is neither blank nor a ``#`` comment."""
    for k, ln in enumerate(text.splitlines(), start=1):
        tok = ln.split()
        if tok and not tok[0].startswith("#"):
            yield k, tok, ln


def _read_uint16(path: str | os.PathLike[str], what: str) -> NDArray[np.uint16]:
    import cv2

    src = str(path)
    if not Path(path).is_file():
        raise InputError(f"{what} file does not exist; check the path.", source=src)
    img = cv2.imread(src, cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InputError(f"OpenCV cannot read this {what} file; expected a 16-bit PNG or TIFF.", source=src)
    if img.ndim != 2 or img.dtype != np.uint16:
        raise InputError(
            f"{what} must be a single-channel 16-bit image; got shape {img.shape} dtype {img.dtype}. "
            "Pass the depth image, not the colour image.",
            source=src,
        )
    return np.asarray(img, dtype=np.uint16)


def _read_depth_scaled(path: str | os.PathLike[str], *, scale: float) -> DepthImage:
    """Read a 16-bit depth PNG/TIFF as metres: ``d / scale`` (0 stays 0 = no data)."""
    if not scale > 0:
        raise InputError(f"scale must be > 0 (units per metre); got {scale}")
    d = _read_uint16(path, "depth image")
    return (d.astype(np.float32) / np.float32(scale)).astype(np.float32)


def read_depth_tum(path: str | os.PathLike[str]) -> DepthImage:
    """Read a TUM RGB-D depth PNG (uint16, 5000 units per metre) as float32 metres.

    Parameters
    ----------
    path : str or path-like
        TUM RGB-D 16-bit depth PNG (5000 units per metre).

    Examples
    --------
    ``read_depth_tum("TUM_depth.png")`` — a 480×640 array, median about 2.4 m for Open3D's
    sample frame.
    """
    return _read_depth_scaled(path, scale=TUM_DEPTH_PER_M)


def read_depth_sun(path: str | os.PathLike[str]) -> DepthImage:
    """Read a SUN RGB-D depth PNG as float32 metres.

    The file's uint16 values are bit-rotated: ``d = (d >> 3) | (d << 13)`` (16 bits), then
    millimetres, as Open3D's ``create_from_sun_format`` decodes them.

    Parameters
    ----------
    path : str or path-like
        SUN RGB-D 16-bit depth PNG (bit-rotated millimetres).
    """
    d = _read_uint16(path, "SUN depth image").astype(np.uint32)
    mm = ((d >> 3) | (d << 13)) & 0xFFFF
    return (mm.astype(np.float32) / np.float32(1000.0)).astype(np.float32)


def read_pnm(path: str | os.PathLike[str]) -> NDArray[Any]:
    """Read a binary PGM (P5) or PPM (P6) image.

    Parameters
    ----------
    path : str or path-like
        Binary PGM (P5) or PPM (P6) file.

    Returns
    -------
    ndarray
        (H, W) for P5 or (H, W, 3) RGB for P6; uint8 when maxval < 256, else uint16 (the file's
        big-endian samples converted to native order).

    Raises
    ------
    InputError
        If the file is not binary PGM/PPM, its header is malformed, or the data is truncated.
    """
    src = str(path)
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read the PNM file ({exc.strerror}); check the path.", source=src) from None
    magic = raw[:2]
    if magic not in (b"P5", b"P6"):
        raise InputError(
            f"expected a binary PGM (P5) or PPM (P6) file; it starts with {raw[:2]!r}.", source=src
        )
    vals: list[int] = []
    pos = 2
    n = len(raw)
    while len(vals) < 3:
        while pos < n and raw[pos : pos + 1].isspace():
            pos += 1
        if pos < n and raw[pos : pos + 1] == b"#":
            while pos < n and raw[pos : pos + 1] not in (b"\n", b"\r"):
                pos += 1
            continue
        start = pos
        while pos < n and raw[pos : pos + 1].isdigit():
            pos += 1
        if start == pos:
            raise InputError(
                "PNM header must give width, height and maxval as decimal numbers; it is malformed.",
                source=src,
            )
        vals.append(int(raw[start:pos]))
    pos += 1  # exactly one whitespace byte before the data
    width, height, maxval = vals
    if width <= 0 or height <= 0 or not 0 < maxval < 65536:
        raise InputError(
            f"PNM header has width {width}, height {height}, maxval {maxval}; expected positive sizes "
            "and 1 ≤ maxval ≤ 65535.",
            source=src,
        )
    channels = 3 if magic == b"P6" else 1
    dt = np.dtype(">u2") if maxval > 255 else np.dtype("u1")
    need = width * height * channels * dt.itemsize
    if n - pos < need:
        raise InputError(
            f"PNM data is {n - pos} bytes; {width}×{height}×{channels} samples of {dt.itemsize} byte(s) "
            f"= {need} were declared. The file is truncated.",
            source=src,
        )
    img = np.frombuffer(raw, dtype=dt, count=width * height * channels, offset=pos)
    img = img.astype(dt.newbyteorder("=")) if dt.itemsize > 1 else img.copy()
    return img.reshape((height, width, 3) if channels == 3 else (height, width))


def read_depth_nyu(path: str | os.PathLike[str]) -> DepthImage:
    """Read an NYU Depth raw-disparity PGM as float32 metres.

    ``depth = 351.3 / (1092.5 − raw)``; where that is ≤ 0 or not finite (raw 2047 = no data,
    and any raw ≥ 1092.5) the depth is 0.  Raw disparity is 11-bit: when the big-endian
    samples exceed 2047 but the byte-swapped ones do not (Open3D's NYU sample), the file is read
    as little-endian.

    Parameters
    ----------
    path : str or path-like
        NYU Depth raw-disparity PGM (P5, 16-bit).

    Raises
    ------
    InputError
        If the file is not a 16-bit single-channel PGM or its samples are not 11-bit disparities in
        either byte order.
    """
    raw = read_pnm(path)
    if raw.ndim != 2 or raw.dtype != np.uint16:
        raise InputError(
            f"NYU depth must be a 16-bit PGM (P5, maxval 65535); got shape {raw.shape} dtype {raw.dtype}.",
            source=str(path),
        )
    if raw.size and raw.max() > 2047:
        swapped = raw.byteswap()
        if swapped.max() > 2047:
            raise InputError(
                f"NYU raw disparity is 11-bit (0..2047), but the samples reach {raw.max()} in big-endian "
                f"and {swapped.max()} in little-endian order; this is not a raw NYU depth file.",
                source=str(path),
            )
        raw = swapped  # the NYU samples are stored little-endian, against the PGM rule
    with np.errstate(divide="ignore"):
        depth = NYU_DEPTH_A / (NYU_DEPTH_B - raw.astype(np.float64))
    depth[~np.isfinite(depth) | (depth <= 0)] = 0.0
    return depth.astype(np.float32)


def read_rgbd_match(path: str | os.PathLike[str]) -> list[tuple[Path, Path]]:
    """Read an Open3D ``rgbd.match`` file: lines ``<depth> <color>`` → absolute path pairs.

    Parameters
    ----------
    path : str or path-like
        The ``rgbd.match`` file; its entries are relative to its folder.

    Returns
    -------
    list of (depth path, colour path)
        Paths resolved relative to the match file's folder.
    """
    src = str(path)
    p = Path(path)
    text = _read_text(p, "match file")
    pairs = []
    for k, tok, ln in _data_lines(text):
        if len(tok) != 2:
            raise InputError(f"line {k}: expected '<depth file> <colour file>'; got {ln!r}", source=src)
        pairs.append((p.parent / tok[0], p.parent / tok[1]))
    return pairs


def read_redwood_log(path: str | os.PathLike[str]) -> list[Transform]:
    """Read a Redwood / Open3D ``.log`` trajectory: blocks of a metadata line and a 4×4 matrix.

    Each block is a line of three integers (frame ids) and four rows of the row-major
    camera-to-world matrix.

    Parameters
    ----------
    path : str or path-like
        The ``.log`` trajectory (translations in metres).

    Returns
    -------
    list of ndarray, shape (4, 4), float64
        ``T_world_cam`` of each block, in file order.

    Raises
    ------
    InputError
        If the file's line count is not a multiple of 5 or a block is malformed.
    """
    src = str(path)
    text = _read_text(Path(path), "trajectory file")
    lines = [ln.split() for ln in text.splitlines() if ln.strip()]
    if len(lines) % 5:
        raise InputError(
            f"a .log trajectory has blocks of 5 lines (metadata + 4 matrix rows); got {len(lines)} lines.",
            source=src,
        )
    poses = []
    for b in range(0, len(lines), 5):
        meta, rows = lines[b], lines[b + 1 : b + 5]
        if len(meta) != 3 or any(len(r) != 4 for r in rows):
            raise InputError(
                f"block {b // 5} (line {b + 1}) must be a line of 3 ids and 4 lines of 4 numbers; "
                f"got {[len(meta), *map(len, rows)]} values per line.",
                source=src,
            )
        try:
            T = np.array(rows, dtype=np.float64)
        except ValueError:
            raise InputError(
                f"block {b // 5} (line {b + 1}) has a non-numeric matrix entry.", source=src
            ) from None
        if not np.all(np.isfinite(T)) or not np.allclose(T[3], [0, 0, 0, 1], atol=1e-6):
            raise InputError(
                f"block {b // 5} must be a finite 4×4 transform with last row 0 0 0 1; got {T[3].tolist()}",
                source=src,
            )
        poses.append(T)
    return poses


def write_redwood_log(
    path: str | os.PathLike[str],
    poses: Sequence[ArrayLike],
    *,
    metadata: Sequence[tuple[int, int, int]] | None = None,
) -> None:
    """Write ``T_world_cam`` poses as a Redwood ``.log`` trajectory.

    Parameters
    ----------
    path : str or path-like
        Output ``.log`` file (overwritten).
    poses : sequence of (4, 4) arrays
        Camera-to-world transforms.
    metadata : sequence of (int, int, int), optional
        The id line of each block; default ``(i, i, i + 1)``, as in Open3D's samples.
    """
    Ts = [check_array(T, f"poses[{i}]", shape=(4, 4), finite=True) for i, T in enumerate(poses)]
    if metadata is None:
        metadata = [(i, i, i + 1) for i in range(len(Ts))]
    if len(metadata) != len(Ts):
        raise InputError(f"metadata must have one entry per pose ({len(Ts)}); got {len(metadata)}")
    out = []
    for meta, T in zip(metadata, Ts, strict=True):
        if len(meta) != 3:
            raise InputError(f"each metadata entry must be 3 integers; got {meta!r}")
        out.append("\t".join(str(int(m)) for m in meta))
        out.extend(" ".join(f"{v:.17g}" for v in row) for row in T)
    Path(path).write_text("\n".join(out) + "\n", encoding="utf-8")


_CAMERA_JSON_FORM = (
    "expected Open3D's camera intrinsics JSON, a PinholeCameraIntrinsic "
    '{"width": W, "height": H, "intrinsic_matrix": [fx, 0, 0, 0, fy, 0, cx, cy, 1]} '
    "(the 3×3 matrix column-major, pixels), or a PinholeCameraParameters file of Open3D's viewer "
    '(its "intrinsic" is read); write one by hand, or with open3d.io.write_pinhole_camera_intrinsic'
    "(path, open3d.camera.PinholeCameraIntrinsic(W, H, fx, fy, cx, cy))"
)
"""What :func:`read_camera_json` reads, and how to make one: said when a file is not that."""


def read_camera_json(path: str | os.PathLike[str]) -> CameraIntrinsics:
    """Read Open3D's pinhole camera JSON (``width``, ``height``, column-major ``intrinsic_matrix``).

    Parameters
    ----------
    path : str or path-like
        Open3D ``PinholeCameraIntrinsic`` JSON file (focal lengths and principal point in pixels),
        or a ``PinholeCameraParameters`` one (Open3D's viewer saves these), whose ``intrinsic``
        is read and ``extrinsic`` ignored.

    Raises
    ------
    InputError
        If a key is missing or the matrix is not 9 numbers of the form fx 0 0 0 fy 0 cx cy 1.
    """
    src = str(path)
    text = _read_text(path, "camera JSON")
    try:
        obj = json.loads(text, object_pairs_hook=json_object)
    except InputError as exc:  # a key given twice
        raise InputError(f"{exc.detail}; {_CAMERA_JSON_FORM}.", source=src) from None
    except json.JSONDecodeError as exc:
        log = (  # a Redwood trajectory given for the camera (the Open3D layout has both)
            "; a .log file is a camera trajectory (odometry.log, trajectory.log), not intrinsics"
            if Path(path).suffix.lower() == ".log"
            else ""
        )
        raise InputError(f"not valid JSON ({exc}){log}; {_CAMERA_JSON_FORM}.", source=src) from None
    if isinstance(obj, dict) and "width" not in obj and isinstance(obj.get("intrinsic"), dict):
        obj = obj["intrinsic"]  # PinholeCameraParameters: the intrinsics beside an extrinsic
    missing = [
        k for k in ("width", "height", "intrinsic_matrix") if not isinstance(obj, dict) or k not in obj
    ]
    if missing:
        raise InputError(
            f"camera JSON must have keys width, height, intrinsic_matrix; missing {', '.join(missing)}: "
            f"{_CAMERA_JSON_FORM}.",
            source=src,
        )
    try:
        m = np.asarray(obj["intrinsic_matrix"], dtype=np.float64)
    except (TypeError, ValueError):
        m = np.zeros(0)
    if m.shape != (9,):
        raise InputError(
            f"intrinsic_matrix must be 9 numbers (3×3 column-major); got {obj['intrinsic_matrix']!r}",
            source=src,
        )
    K = m.reshape(3, 3).T  # column-major storage
    try:
        return CameraIntrinsics.from_matrix(K, width=obj["width"], height=obj["height"])
    except InputError as exc:
        raise InputError(exc.detail, source=src) from None


def read_pcl_calib_xml(
    path: str | os.PathLike[str], *, sensor: str = "depth", size: tuple[int, int] | None = None
) -> CameraIntrinsics:
    """Read a PCL grabber calibration XML (``<rgb>`` and ``<depth>`` focal lengths, principal point).

    Parameters
    ----------
    path : str or path-like
        PCL grabber calibration XML (focal lengths and principal point in pixels).
    sensor : {"depth", "rgb"}, default "depth"
        Which block to read.
    size : (int, int), optional
        Image (width, height) in pixels.  The file gives none; without ``size``, 640×480 (the
        Kinect's) is assumed for a principal point inside it, otherwise twice the principal
        point rounded up, and a warning says so.

    Raises
    ------
    InputError
        If the file is not XML or the block lacks a value.
    """
    src = str(path)
    if sensor not in ("depth", "rgb"):
        raise InputError(f"sensor must be 'depth' or 'rgb'; got {sensor!r}")
    text = _read_text(Path(path), "calibration XML")
    try:
        # the file has two top-level elements, so wrap it to make one document
        body = text.split("?>", 1)[1] if text.lstrip().startswith("<?xml") else text
        root = ET.fromstring(f"<calib>{body}</calib>")
    except ET.ParseError as exc:
        raise InputError(f"not valid XML ({exc}).", source=src) from None
    block = root.find(sensor)
    if block is None:
        raise InputError(f"calibration XML has no <{sensor}> element.", source=src)
    vals = {}
    for key in ("focal_length_x", "focal_length_y", "principal_point_x", "principal_point_y"):
        el = block.find(key)
        try:
            vals[key] = float(el.text or "") if el is not None else None
        except ValueError:
            vals[key] = None
        if vals[key] is None:
            raise InputError(f"<{sensor}> has no numeric <{key}>.", source=src)
    cx, cy = float(vals["principal_point_x"] or 0), float(vals["principal_point_y"] or 0)
    if size is not None:
        if (
            not isinstance(size, tuple | list)
            or len(size) != 2
            or any(isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1 for v in size)
        ):
            raise InputError(f"size must be (width, height) in pixels; got {size!r}", source="size")
        width, height = int(size[0]), int(size[1])
    else:
        width = 640 if cx < 640 else int(np.ceil(2 * cx))
        height = 480 if cy < 480 else int(np.ceil(2 * cy))
        warnings.warn(
            f"{src}: the calibration gives no image size; {width}×{height} assumed (pass "
            "size=(width, height) of your images)",
            stacklevel=2,
        )
    return CameraIntrinsics(
        fx=float(vals["focal_length_x"] or 0),
        fy=float(vals["focal_length_y"] or 0),
        cx=cx,
        cy=cy,
        width=width,
        height=height,
    )


def read_redwood_sequence(
    folder: str | os.PathLike[str],
    *,
    camera: str | os.PathLike[str] | CameraIntrinsics | None = None,
    observer: str = "camera",
    dt: float = 1.0,
) -> FrameSequence:
    """Read a recorded RGB-D sequence in the Redwood / Open3D layout as a :class:`~mvrec.data.Sequence`.

    The layout Open3D's reconstruction system reads and writes: ``color/`` and ``depth/``
    (16-bit PNG, millimetres, 0 = no data), paired by ``rgbd.match`` if present, else by file
    stem (then every image must have its partner: no frame is left out unsaid, as the ``.log``
    poses are matched to the pairs by position); the intrinsics in a ``camera*.json``
    (:func:`read_camera_json`); the camera poses in ``.log`` trajectories (:func:`read_redwood_log`).  ``odometry.log`` becomes each frame's
    ``T_odom_cam`` (what the robot believes: the multi-view pipelines need it) and
    ``trajectory.log`` its ``T_world_cam`` (ground truth), each only if present.

    Parameters
    ----------
    folder : path-like
        The sequence folder.
    camera : path-like or CameraIntrinsics, optional
        The intrinsics, or their JSON file; default the folder's one ``camera*.json``.
    observer : str, default "camera"
        Observer name of the frames.
    dt : float, default 1.0
        Seconds between frames (the layout has no time stamps); frame i is at ``i · dt``.

    Returns
    -------
    Sequence
        One frame per image pair, in order, without ground truth objects.

    Raises
    ------
    InputError
        Naming the folder or file: no image pairs, an image without its partner (without
        ``rgbd.match``), no (or several) camera files, a trajectory with another number of poses
        than image pairs, an image of the wrong size.
    """
    from mvrec.data.frame import Frame
    from mvrec.data.frame import Sequence as _Sequence
    from mvrec.data.images import read_depth_png, read_rgb

    base = Path(folder)
    if not base.is_dir():
        raise InputError("not an existing folder; give the sequence folder", source=str(base))
    if not (isinstance(dt, int | float) and np.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be a positive number of seconds; got {dt!r}", source="dt")
    match = base / "rgbd.match"
    pairs = read_rgbd_match(match) if match.is_file() else _pairs_by_stem(base)
    if not pairs:
        raise InputError(
            "no RGB-D image pairs: expected rgbd.match, or color/ and depth/ with files of the same "
            "name (depth as 16-bit PNG in millimetres)",
            source=str(base),
        )
    if isinstance(camera, CameraIntrinsics):
        K = camera
    else:
        if camera is None:
            found = sorted(base.glob("camera*.json"))
            if len(found) != 1:
                what = "no camera*.json" if not found else f"several ({', '.join(p.name for p in found)})"
                raise InputError(
                    f"{what} for the intrinsics; pass camera= in Python, or --camera FILE to mvrec run "
                    "(a CameraIntrinsics, or Open3D's camera JSON)",
                    source=str(base),
                )
            camera = found[0]
        K = read_camera_json(camera)
    poses: dict[str, list[Transform] | None] = {}
    for key, name in (("odom", "odometry.log"), ("world", "trajectory.log")):
        path = base / name
        poses[key] = [_nearest_rigid(T, path) for T in read_redwood_log(path)] if path.is_file() else None
        got = poses[key]
        if got is not None and len(got) != len(pairs):
            unused = _images_in_no_pair(base, pairs)
            why = (
                f"; these images are in no pair ({match.name} leaves them out): {_few(unused)}"
                if unused
                else ""
            )
            raise InputError(
                f"{len(got)} poses for {len(pairs)} image pair{'' if len(pairs) == 1 else 's'}; a .log trajectory needs one pose per "
                f"frame, in the order of the pairs{why}",
                source=str(path),
            )
    size = (K.height, K.width)
    frames = []
    for i, (d_path, c_path) in enumerate(pairs):
        odom, world = poses["odom"], poses["world"]
        frames.append(
            Frame(
                t=i * float(dt),
                observer=observer,
                intrinsics=K,
                rgb=read_rgb(c_path, expected_size=size),
                depth=read_depth_png(d_path, expected_size=size),
                T_odom_cam=None if odom is None else odom[i],
                T_world_cam=None if world is None else world[i],
                index=i,
            )
        )
    return _Sequence(frames=tuple(frames), name=base.name)


def _few(names: Sequence[str], limit: int = 5) -> str:
    """``names`` joined by commas, the first ``limit`` of them and how many more."""
    more = f" and {len(names) - limit} more" if len(names) > limit else ""
    return ", ".join(names[:limit]) + more


def _pairs_by_stem(base: Path) -> list[tuple[Path, Path]]:
    """(depth, colour) pairs of ``depth/*.png`` and ``color/*.{jpg,jpeg,png}`` of the same stem.

    Raises
    ------
    InputError
        If an image has no partner or two colour images share a stem: a pose log gives poses
        by position, so a dropped image would shift every later pose onto another image.
    """
    depth = _images(base, "depth")
    colour_files = _images(base, "color")
    if not depth or not colour_files:
        return []  # not this layout at all: the caller's "no RGB-D image pairs" says what is expected
    colour: dict[str, list[Path]] = {}
    for p in colour_files:
        colour.setdefault(p.stem, []).append(p)
    twice = [f"color/{{{', '.join(p.name for p in ps)}}}" for ps in colour.values() if len(ps) > 1]
    if twice:
        raise InputError(
            f"several colour images of one name, so the depth image of that name has no single "
            f"partner: {_few(twice)}; remove all but one of each, or give rgbd.match "
            "('<depth file> <colour file>' per line) to pair the images",
            source=str(base),
        )
    depth_stems = {p.stem for p in depth}
    lonely = [f"depth/{p.name} has no colour image color/{p.stem}.*" for p in depth if p.stem not in colour]
    lonely += [
        f"color/{ps[0].name} has no depth image depth/{s}.png"
        for s, ps in sorted(colour.items())
        if s not in depth_stems
    ]
    if lonely:
        raise InputError(
            f"images are paired by name, and {len(lonely)} {'has' if len(lonely) == 1 else 'have'} no "
            f"partner: {_few(lonely)}. Add the missing images, remove the unpaired files, or give "
            "rgbd.match ('<depth file> <colour file>' per line) to choose the pairs. (No frame is left out silently: the .log "
            "trajectories' poses are matched to the pairs by position.)",
            source=str(base),
        )
    return [(p, colour[p.stem][0]) for p in depth]


def _images_in_no_pair(base: Path, pairs: Sequence[tuple[Path, Path]]) -> list[str]:
    """Names (``depth/…``, ``color/…``) of the folder's images that no pair uses."""
    used = {os.path.normpath(p) for pair in pairs for p in pair}
    return [
        f"{sub}/{p.name}"
        for sub in ("depth", "color")
        for p in _images(base, sub)
        if os.path.normpath(p) not in used
    ]


def _images(base: Path, sub: str) -> list[Path]:
    """The images of ``base/sub`` in name order: ``depth/*.png``, ``color/*.{jpg,jpeg,png}``."""
    suffixes = (".png",) if sub == "depth" else _COLOUR_SUFFIXES
    folder = base / sub
    return sorted(p for p in folder.iterdir() if p.suffix.lower() in suffixes) if folder.is_dir() else []


_ROTATION_ROUNDING = 1e-3
"""Largest ``max |R Rᵀ − I|`` of a pose read from text that is taken as rounding (and projected
onto the nearest rotation); Open3D's sample odometry.log deviates by 1e-6."""


def _nearest_rigid(T: Transform, source: Path) -> Transform:
    """``T`` with its rotation replaced by the nearest rotation (SVD), if it is off by rounding only."""
    R = T[:3, :3]
    off = float(np.max(np.abs(R @ R.T - np.eye(3))))
    if off > _ROTATION_ROUNDING or np.linalg.det(R) <= 0:
        raise InputError(
            f"a pose's rotation is not a rotation (max |R Rᵀ − I| = {off:.2g}, det {np.linalg.det(R):.3g}); "
            "the file must hold camera-to-world rigid transforms",
            source=str(source),
        )
    U, _, Vt = np.linalg.svd(R)
    out = T.copy()
    out[:3, :3] = U @ Vt
    return out


def read_tum_trajectory(path: str | os.PathLike[str]) -> tuple[FloatArray, list[Transform]]:
    """Read a TUM RGB-D trajectory: lines ``timestamp tx ty tz qx qy qz qw`` (``#`` comments).

    The pose is the camera's optical centre and orientation in the world frame (camera-to-world,
    quaternion scalar last), as the TUM benchmark's ``groundtruth.txt`` and its evaluation tools.

    Parameters
    ----------
    path : str or path-like
        Trajectory text file (seconds, metres, unit quaternion x y z w).

    Returns
    -------
    (times, poses)
        Times in seconds, increasing (shape (n,)), and ``T_world_cam`` per line.

    Raises
    ------
    InputError
        Naming the file and line: not 8 numbers, a zero quaternion, times not increasing.
    """
    from scipy.spatial.transform import Rotation

    src = str(path)
    text = _read_text(Path(path), "trajectory file")
    times: list[float] = []
    poses: list[Transform] = []
    for k, tok, ln in _data_lines(text):
        try:
            v = np.array([float(x) for x in tok], dtype=np.float64)
        except ValueError:
            v = np.empty(0)
        if v.shape != (8,) or not np.all(np.isfinite(v)):
            raise InputError(f"line {k}: expected 'timestamp tx ty tz qx qy qz qw'; got {ln!r}", source=src)
        if np.linalg.norm(v[4:]) < 1e-9:
            raise InputError(f"line {k}: the quaternion is zero", source=src)
        if times and v[0] <= times[-1]:
            raise InputError(f"line {k}: time {v[0]} is not after the line before ({times[-1]})", source=src)
        T = np.eye(4)
        T[:3, :3] = Rotation.from_quat(v[4:]).as_matrix()
        T[:3, 3] = v[1:4]
        times.append(float(v[0]))
        poses.append(T)
    if not poses:
        raise InputError("no pose in the trajectory file", source=src)
    return np.asarray(times), poses


def _read_stamped_list(path: Path) -> list[tuple[float, Path]]:
    """A TUM ``rgb.txt`` / ``depth.txt``: lines ``timestamp filename`` → (time, absolute path)."""
    src = str(path)
    text = _read_text(path, "list")
    out = []
    for k, tok, ln in _data_lines(text):
        try:
            t = float(tok[0])
        except ValueError:
            t = math.nan
        if len(tok) != 2 or not math.isfinite(t):
            raise InputError(f"line {k}: expected 'timestamp filename'; got {ln!r}", source=src)
        out.append((t, path.parent / tok[1]))
    return out


def _gap_to_nearest(sorted_times: FloatArray, times: FloatArray) -> FloatArray:
    """For each of ``times``, its distance to the nearest of ``sorted_times`` (ascending, not
    empty), seconds."""
    j = np.searchsorted(sorted_times, times)  # sorted_times[j - 1] < t <= sorted_times[j]
    after = np.abs(sorted_times[np.minimum(j, len(sorted_times) - 1)] - times)
    before = np.abs(sorted_times[np.maximum(j - 1, 0)] - times)
    return np.asarray(np.minimum(after, before), dtype=np.float64)


def _associate(a: list[float], b: list[float], max_dt: float) -> list[tuple[int, int]]:
    """One-to-one pairs (i, j) of times within ``max_dt``, closest first; sorted by ``a``'s index."""
    ta, tb = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    ob = np.argsort(tb, kind="stable")  # each a's candidates: a window of the sorted b times …
    lo = np.searchsorted(tb[ob], ta - 2 * max_dt, side="left")
    hi = np.searchsorted(tb[ob], ta + 2 * max_dt, side="right")
    window = [(i, int(j)) for i in range(len(ta)) for j in ob[lo[i] : hi[i]]]
    cand = np.array(window, dtype=np.int64).reshape(-1, 2)
    gap = np.abs(ta[cand[:, 0]] - tb[cand[:, 1]])
    cand, gap = cand[gap <= max_dt], gap[gap <= max_dt]  # … then the exact test
    order = np.lexsort((cand[:, 1], cand[:, 0], gap))  # closest first; ties by index, as row-major
    used_a: set[int] = set()
    used_b: set[int] = set()
    pairs = []
    for i, j in cand[order]:
        if int(i) not in used_a and int(j) not in used_b:
            used_a.add(int(i))
            used_b.add(int(j))
            pairs.append((int(i), int(j)))
    return sorted(pairs)


#: Two times closer than this are one, seconds: TUM stamps have 6 decimals, and two files
#: rounding the same instant may differ in the last one.
_STAMP_RESOLUTION = 2e-6


def _poses_at(
    times: FloatArray, track: tuple[FloatArray, list[Transform]], max_gap: float
) -> list[Transform | None]:
    """Poses of a trajectory interpolated at ``times`` (linear position, spherical rotation).

    None where a time lies outside the trajectory or between two poses more than ``max_gap``
    seconds apart (no pose is made up across a gap); a time on a pose gets that pose.
    """
    from scipy.spatial.transform import Rotation, Slerp

    tt, Ts = track
    times = np.asarray(times, dtype=np.float64)
    if len(tt) == 1:
        return [Ts[0].copy() if abs(t - tt[0]) <= max_gap else None for t in times]
    left = np.searchsorted(tt, times)  # tt[left - 1] < t <= tt[left]; 0 only at t = tt[0] (in range)
    k = np.clip(left, 1, len(tt) - 1)
    ok = (times >= tt[0]) & (times <= tt[-1]) & ((left == 0) | (tt[k] - tt[k - 1] <= max_gap))
    # a time on a pose (within the stamps' last decimal) needs no interpolation, however far
    # the poses are apart: one pose per frame, 1 s apart, was refused for all but the first
    ok |= _gap_to_nearest(tt, times) <= _STAMP_RESOLUTION
    at = np.clip(times[ok], tt[0], tt[-1])  # a time on the first or last pose may lie 2 µs beyond it
    R = Slerp(tt, Rotation.from_matrix(np.stack([T[:3, :3] for T in Ts])))(at).as_matrix()
    P = np.stack([T[:3, 3] for T in Ts])
    p = np.stack([np.interp(at, tt, P[:, c]) for c in range(3)], axis=1)
    out: list[Transform | None] = [None] * len(times)
    for n, idx in enumerate(np.flatnonzero(ok)):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R[n], p[n]
        out[int(idx)] = T
    return out


def read_tum_sequence(
    folder: str | os.PathLike[str],
    *,
    camera: str | os.PathLike[str] | CameraIntrinsics,
    odometry: str | os.PathLike[str] | None = None,
    max_dt: float = 0.02,
    max_gap: float = 0.1,
    observer: str = "camera",
    depth_per_m: float | None = None,
) -> FrameSequence:
    """Read a recorded RGB-D sequence in the TUM RGB-D benchmark's layout as a :class:`~mvrec.data.Sequence`.

    ``rgb.txt`` and ``depth.txt`` list time-stamped images (depth as 16-bit PNG, 5000 per
    metre, :func:`read_depth_tum`, unless ``depth_per_m`` says otherwise); each depth image is
    paired with the colour image nearest in time, within ``max_dt``, one to one (as the
    benchmark's ``associate.py``).  A frame's time is its depth image's.  Depth images left
    without a colour image are left out, with a ``UserWarning`` that counts and names them
    (colour images left without depth are left out silently: a frame is a depth image).  ``groundtruth.txt``, if present, gives
    ``T_world_cam``; ``odometry`` (a trajectory in the same format, e.g. from visual odometry or
    the robot) gives ``T_odom_cam``, which the multi-view pipelines need.  Both are interpolated
    at the frame times (:func:`read_tum_trajectory`).

    Parameters
    ----------
    folder : path-like
        The sequence folder.
    camera : path-like or CameraIntrinsics
        The colour camera's intrinsics (depth is registered to it), or their Open3D JSON file
        (:func:`read_camera_json`).  The layout does not hold them.
    odometry : path-like, optional
        Trajectory file of the poses the robot believes (TUM format).
    max_dt : float, default 0.02
        Seconds: largest time difference of a colour and a depth image paired (the benchmark's).
    max_gap : float, default 0.1
        Seconds: no pose is interpolated between two trajectory poses further apart than this,
        nor outside the trajectory; such frames get None (a multi-view pipeline then refuses them).
        A frame whose time is a pose's (within 2 µs) gets that pose, however far apart the poses.
    observer : str, default "camera"
    depth_per_m : float, optional
        Depth PNG units per metre; default TUM's 5000.  1000 reads millimetre PNGs (another
        sensor's recording written in TUM's layout).  Given, the depth is taken as meant: the
        warning below is for the default only.

    Returns
    -------
    Sequence
        One frame per associated pair, in time order.

    Warns
    -----
    UserWarning
        If some depth images have no colour image within ``max_dt`` (they are left out).
    DepthScaleWarning
        Without ``depth_per_m``, if the median depth (> 0) of the first 10 frames is under
        0.5 m (:data:`TUM_NEAREST_MEDIAN_M`): millimetre PNGs read at 5000 per metre come out 5×
        too near.  The depth is read as it is; the warning says what it would be at 1000 per
        metre and how to choose (a real close-up, e.g. a RealSense D405's from 7 cm, is the
        same numbers: give ``depth_per_m=5000``).

    Raises
    ------
    ToleranceError
        If ``max_dt`` or ``max_gap`` is not a positive number of seconds (an InputError naming it).
    InputError
        Naming the folder or file: a list missing or malformed, no pair within ``max_dt``, an
        image of the wrong size, a malformed trajectory; or ``depth_per_m`` not a positive number.
    """
    from mvrec.data.frame import Frame
    from mvrec.data.frame import Sequence as _Sequence
    from mvrec.data.images import read_depth_png, read_rgb

    base = Path(folder)
    if not base.is_dir():
        raise InputError("not an existing folder; give the sequence folder", source=str(base))
    for name, v in (("max_dt", max_dt), ("max_gap", max_gap)):
        if not _is_positive_number(v):
            raise ToleranceError(name, v)
    if depth_per_m is not None and not _is_positive_number(depth_per_m):
        raise InputError(
            f"depth_per_m must be a positive number of depth units per metre (TUM's 5000; 1000 for "
            f"millimetre PNGs); got {depth_per_m!r}",
            source="depth_per_m",
        )
    K = camera if isinstance(camera, CameraIntrinsics) else read_camera_json(camera)
    for name in ("rgb.txt", "depth.txt"):
        if not (base / name).is_file():
            raise InputError(
                f"no {name}: not a TUM RGB-D sequence folder (rgb.txt, depth.txt, rgb/, depth/)",
                source=str(base),
            )
    rgb = _read_stamped_list(base / "rgb.txt")
    depth = _read_stamped_list(base / "depth.txt")
    depth_t, rgb_t = [t for t, _ in depth], [t for t, _ in rgb]
    pairs = _associate(depth_t, rgb_t, float(max_dt))
    if not pairs:
        nearest = (
            float(_gap_to_nearest(np.sort(rgb_t), np.asarray(depth_t)).min()) if rgb and depth else math.inf
        )
        raise InputError(
            f"no depth image has a colour image within max_dt = {max_dt} s ({len(depth)} depth, {len(rgb)} colour; "
            f"the nearest pair is {nearest:.3f} s apart). "
            "A larger tolerance pairs them: read_tum_sequence(max_dt=...), or mvrec run --max-dt.",
            source=str(base),
        )
    if len(pairs) < len(depth):
        paired = {i for i, _ in pairs}
        lost = [
            f"{p.relative_to(base) if p.is_relative_to(base) else p} at t={t:.6f} s"
            for i, (t, p) in enumerate(depth)
            if i not in paired
        ]
        warnings.warn(
            f"{base / 'depth.txt'}: {len(lost)} of {len(depth)} depth images "
            f"{'has' if len(lost) == 1 else 'have'} no colour image within max_dt = {max_dt} s (or its "
            f"nearest went to a nearer depth image) and {'is' if len(lost) == 1 else 'are'} left out, as TUM's "
            f"associate.py does: {_few(lost, 3)}. A larger tolerance pairs them: read_tum_sequence(max_dt=...), "
            "or mvrec run --max-dt.",
            stacklevel=2,
        )
    # the lists need not be sorted (hand-written or merged): frames follow the depth times
    pairs.sort(key=lambda ij: (depth[ij[0]][0], ij[0]))
    times = np.array([depth[i][0] for i, _ in pairs])
    gt = base / "groundtruth.txt"
    world = _poses_at(times, read_tum_trajectory(gt), max_gap) if gt.is_file() else [None] * len(times)
    odom = (
        _poses_at(times, read_tum_trajectory(odometry), max_gap)
        if odometry is not None
        else [None] * len(times)
    )
    size = (K.height, K.width)
    per_m = TUM_DEPTH_PER_M if depth_per_m is None else float(depth_per_m)
    frames = []
    for n, (i, j) in enumerate(pairs):
        # x / per_m, size checked: at TUM's 5000, read_depth_tum's values exactly (every uint16)
        d = read_depth_png(depth[i][1], depth_scale_mm=1000.0 / per_m, expected_size=size)
        frames.append(
            Frame(
                t=float(times[n]),
                observer=observer,
                intrinsics=K,
                rgb=read_rgb(rgb[j][1], expected_size=size),
                depth=d,
                T_world_cam=world[n],
                T_odom_cam=odom[n],
                index=n,
            )
        )
    if depth_per_m is None:
        _warn_if_too_near([f.depth for f in frames[:_SCALE_CHECK_FRAMES]], base / "depth.txt")
    return _Sequence(frames=tuple(frames), name=base.name)


def _warn_if_too_near(depths: Sequence[DepthImage | None], depth_list: Path) -> None:
    """A DepthScaleWarning if the median depth (> 0) of ``depths``, read at TUM's 5000 per metre,
    is under :data:`TUM_NEAREST_MEDIAN_M`: the PNGs may be millimetres (see read_tum_sequence)."""
    seen = np.concatenate([d[d > 0] for d in depths if d is not None] or [np.zeros(0, np.float32)])
    if not seen.size:
        return  # no depth at all: the pipelines say so (NoDepthWarning, and an error for a whole sequence)
    median = float(np.median(seen))
    if median >= TUM_NEAREST_MEDIAN_M:
        return
    # TUM's own depth is a Kinect's millimetres × 5; millimetres are multiples of 5 one time in 5
    fives = float(np.mean(np.rint(seen.astype(np.float64) * TUM_DEPTH_PER_M) % 5 == 0))
    evidence = (
        "Its depth values are multiples of 5, as in TUM's own recordings (a Kinect's millimetres × 5)."
        if fives >= 0.9
        else f"Only {100 * fives:.0f} % of the depth values are multiples of 5; in TUM's own recordings "
        "(a Kinect's millimetres × 5) all are."
    )
    n = len(depths)
    warnings.warn(
        f"{depth_list}: the depth images, read at TUM's {TUM_DEPTH_PER_M:g} units per metre, have a "
        f"median depth of {median:.3g} m over {'the first frame' if n == 1 else f'the first {n} frames'}, "
        f"nearer than {TUM_NEAREST_MEDIAN_M:g} m; at 1000 per metre (millimetres, as Redwood and most "
        f"RGB-D drivers store depth) it would be {median * TUM_DEPTH_PER_M / 1000.0:.3g} m. {evidence} "
        "If the PNGs hold millimetres, read them with read_tum_sequence(depth_per_m=1000) (mvrec run "
        "--depth-per-m 1000); if the scene is that near (a close-up), give depth_per_m=5000 "
        "(--depth-per-m 5000) to say so.",
        DepthScaleWarning,
        stacklevel=3,
    )
