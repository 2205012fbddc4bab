"""SE(3) helpers on 4×4 homogeneous transforms named ``T_<to>_<from>``.

Rotations go through :class:`scipy.spatial.transform.Rotation`.  Quaternions are ordered
(w, x, y, z) inside mvrec; ``quaternion_xyzw_*`` converters exist for file formats that store
(x, y, z, w).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from mvrec._checks import check_array
from mvrec._typing import FloatArray, Points3D, Transform

__all__ = [
    "compose",
    "invert",
    "quaternion_from_transform",
    "rotation_error",
    "rotvec_from_transform",
    "transform_from_quaternion",
    "transform_from_rotation_translation",
    "transform_from_rotvec",
    "transform_points",
    "translation_error",
    "yaw_transform",
]


def transform_from_rotation_translation(R: ArrayLike, t: ArrayLike) -> Transform:
    """Build ``T`` from a 3×3 rotation ``R`` and a translation ``t`` (metres)."""
    R = check_array(R, "R", shape=(3, 3), finite=True)
    t = check_array(t, "t", shape=(3,), finite=True)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def compose(*transforms: ArrayLike) -> Transform:
    """Chain transforms left to right: ``compose(T_a_b, T_b_c) == T_a_c``.

    Examples
    --------
    >>> import numpy as np
    >>> T = transform_from_rotvec([0, 0, np.pi / 2], [1, 0, 0])
    >>> np.allclose(compose(T, invert(T)), np.eye(4))
    True
    """
    out = np.eye(4)
    for i, T in enumerate(transforms):
        out = out @ check_array(T, f"transforms[{i}]", shape=(4, 4), finite=True)
    return out


def invert(T: ArrayLike) -> Transform:
    """Invert a rigid transform exactly: ``invert(T_a_b) == T_b_a``."""
    T = check_array(T, "T", shape=(4, 4), finite=True)
    R = T[:3, :3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


def transform_from_rotvec(rotvec: ArrayLike, t: ArrayLike = (0.0, 0.0, 0.0)) -> Transform:
    """Transform from a rotation vector (axis × angle, radians) and a translation (metres)."""
    rv = check_array(rotvec, "rotvec", shape=(3,), finite=True)
    return transform_from_rotation_translation(Rotation.from_rotvec(rv).as_matrix(), t)


def rotvec_from_transform(T: ArrayLike) -> FloatArray:
    """Rotation vector (radians) of the rotation part of ``T``."""
    T = check_array(T, "T", shape=(4, 4), finite=True)
    return np.asarray(Rotation.from_matrix(T[:3, :3]).as_rotvec(), dtype=np.float64)


def transform_from_quaternion(q_wxyz: ArrayLike, t: ArrayLike = (0.0, 0.0, 0.0)) -> Transform:
    """Transform from a unit quaternion (w, x, y, z) and a translation (metres).

    The quaternion is normalised; a zero quaternion raises :class:`~mvrec.errors.InputError`.
    """
    q = check_array(q_wxyz, "q_wxyz", shape=(4,), finite=True)
    n = np.linalg.norm(q)
    if n < 1e-12:
        from mvrec.errors import InputError

        raise InputError("q_wxyz must be a non-zero quaternion; got all zeros")
    w, x, y, z = q / n
    return transform_from_rotation_translation(Rotation.from_quat([x, y, z, w]).as_matrix(), t)


def quaternion_from_transform(T: ArrayLike) -> FloatArray:
    """Unit quaternion (w, x, y, z) of ``T``'s rotation, with w ≥ 0."""
    T = check_array(T, "T", shape=(4, 4), finite=True)
    x, y, z, w = Rotation.from_matrix(T[:3, :3]).as_quat()
    q = np.array([w, x, y, z])
    return -q if q[0] < 0 else q


def yaw_transform(yaw: float, t: ArrayLike = (0.0, 0.0, 0.0)) -> Transform:
    """Rotation by ``yaw`` radians about the world z axis (up), then translation ``t``."""
    return transform_from_rotvec([0.0, 0.0, float(yaw)], t)


def transform_points(T_to_from: ArrayLike, points_from: ArrayLike) -> Points3D:
    """Map (..., 3) points from frame ``from`` to frame ``to``; NaN points stay NaN."""
    T = check_array(T_to_from, "T_to_from", shape=(4, 4))
    p = check_array(points_from, "points_from")
    if p.shape[-1] != 3:
        from mvrec.errors import InputError

        raise InputError(f"points_from must have shape (..., 3); got {p.shape}")
    return np.asarray(p @ T[:3, :3].T + T[:3, 3], dtype=np.float64)


def rotation_error(T_a: ArrayLike, T_b: ArrayLike) -> float:
    """Angle (radians, in [0, π]) of the relative rotation between two transforms."""
    A = check_array(T_a, "T_a", shape=(4, 4), finite=True)[:3, :3]
    B = check_array(T_b, "T_b", shape=(4, 4), finite=True)[:3, :3]
    c = (np.trace(A.T @ B) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def translation_error(T_a: ArrayLike, T_b: ArrayLike) -> float:
    """Euclidean distance (metres) between the translations of two transforms."""
    A = check_array(T_a, "T_a", shape=(4, 4), finite=True)
    B = check_array(T_b, "T_b", shape=(4, 4), finite=True)
    return float(np.linalg.norm(A[:3, 3] - B[:3, 3]))
