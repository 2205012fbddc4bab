"""SE(3) helpers on 4×4 homogeneous transforms named ``T_<to>_<from>``.

Rotations go through :class:`scipy.spatial.transform.Rotation`.  Quaternions are ordered
(w, x, y, z) inside mvrec; ``quaternion_xyzw_*`` converters exist for file formats that store
(x, y, z, w).

Every function that reads a pose checks that it is one (:func:`mvrec._checks.check_transform`:
finite, rotation part orthonormal with det +1 within 1e-6, last row 0 0 0 1), so a scaled,
reflected or projective 4×4 matrix raises :class:`~mvrec.errors.InputError` instead of giving
a wrong inverse, angle or quaternion.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from mvrec._checks import check_array, check_finite, check_transform, det3
from mvrec._typing import FloatArray, Points3D, Transform
from mvrec.errors import InputError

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
    """Build ``T`` from a 3×3 rotation ``R`` and a translation ``t`` (metres).

    Raises
    ------
    InputError
        If ``R`` is not orthonormal with det +1 (tolerance 1e-6), e.g. scaled or a reflection.
    """
    R = check_array(R, "R", shape=(3, 3), finite=True)
    err = float(np.abs(R @ R.T - np.eye(3)).max())
    det = det3(R.tolist())
    if err > 1e-6 or abs(det - 1.0) > 1e-6:
        raise InputError(
            f"R must be a rotation: orthonormal with det +1 (tolerance 1e-6); got max |R Rᵀ − I| = "
            f"{err:.3g}, det = {det:.6g}. Re-orthonormalise it (e.g. scipy Rotation.from_matrix) "
            "before passing it."
        )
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
        out = out @ check_transform(T, f"transforms[{i}]")
    return out


def invert(T: ArrayLike) -> Transform:
    """Invert a rigid transform exactly: ``invert(T_a_b) == T_b_a``."""
    T = check_transform(T, "T")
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
    T = check_transform(T, "T")
    return np.asarray(Rotation.from_matrix(T[:3, :3]).as_rotvec(), dtype=np.float64)


def transform_from_quaternion(q_wxyz: ArrayLike, t: ArrayLike = (0.0, 0.0, 0.0)) -> Transform:
    """Transform from a unit quaternion (w, x, y, z) and a translation (metres).

    The quaternion is normalised; a zero quaternion raises :class:`~mvrec.errors.InputError`.
    """
    q = check_array(q_wxyz, "q_wxyz", shape=(4,), finite=True)
    n = np.linalg.norm(q)
    if n < 1e-12:
        raise InputError("q_wxyz must be a non-zero quaternion; got all zeros")
    w, x, y, z = q / n
    return transform_from_rotation_translation(Rotation.from_quat([x, y, z, w]).as_matrix(), t)


def quaternion_from_transform(T: ArrayLike) -> FloatArray:
    """Unit quaternion (w, x, y, z) of ``T``'s rotation, with w ≥ 0.

    For a half turn (|w| < 1e-12, within 2e-12 rad of π) both ±q have w ≈ 0 and the sign of
    w is rounding noise, so the largest of |x|, |y|, |z| is made positive instead: the same
    rotation gives the same quaternion whichever side of the ±π wrap it was built from.
    """
    T = check_transform(T, "T")
    x, y, z, w = Rotation.from_matrix(T[:3, :3]).as_quat()
    q = np.array([w, x, y, z])
    if abs(w) < 1e-12:
        v = q[1:]
        if v[int(np.argmax(np.abs(v)))] < 0:
            q = -q
        q[0] = abs(q[0])
        return q
    return -q if q[0] < 0 else q


def yaw_transform(yaw: float, t: ArrayLike = (0.0, 0.0, 0.0)) -> Transform:
    """Rotation by ``yaw`` radians about the world z axis (up), then translation ``t``."""
    return transform_from_rotvec([0.0, 0.0, check_finite(yaw, "yaw")], t)


def transform_points(T_to_from: ArrayLike, points_from: ArrayLike) -> Points3D:
    """Map (..., 3) points from frame ``from`` to frame ``to``; NaN points stay NaN."""
    T = check_transform(T_to_from, "T_to_from")
    p = check_array(points_from, "points_from")
    if p.ndim == 0 or p.shape[-1] != 3:
        raise InputError(f"points_from must have shape (..., 3); got {p.shape}")
    return np.asarray(p @ T[:3, :3].T + T[:3, 3], dtype=np.float64)


def rotation_error(T_a: ArrayLike, T_b: ArrayLike) -> float:
    """Angle (radians, in [0, π]) of the relative rotation between two transforms.

    ``θ = arccos((tr(Aᵀ B) − 1) / 2)``.  Within about 1.4e-4 rad of 0 or π, where the cosine is
    flat and arccos turns its rounding into an error of up to 1e-8 rad (two equal rotations
    gave 2e-8), the angle is taken as ``atan2(sin θ, cos θ)`` instead, with ``sin θ`` the norm
    of the skew-symmetric part of ``Aᵀ B`` (the log map's), which keeps full relative precision.
    """
    A = check_transform(T_a, "T_a")[:3, :3]
    B = check_transform(T_b, "T_b")[:3, :3]
    M = A.T @ B
    c = (np.trace(M) - 1.0) / 2.0
    if abs(c) <= 1.0 - 1e-8:  # arccos is well conditioned here: error ≤ 2e-12 rad
        return float(np.arccos(c))
    s = 0.5 * float(np.linalg.norm([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]]))
    return float(np.arctan2(s, c))


def translation_error(T_a: ArrayLike, T_b: ArrayLike) -> float:
    """Euclidean distance (metres) between the translations of two transforms."""
    A = check_array(T_a, "T_a", shape=(4, 4), finite=True)
    B = check_array(T_b, "T_b", shape=(4, 4), finite=True)
    return float(np.linalg.norm(A[:3, 3] - B[:3, 3]))
