"""VFH: PCL's layout, normalisation, invariances, bad input."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from mvrec.errors import InputError
from mvrec.geometry import transform_from_rotvec, transform_points
from mvrec.perception.vfh import VFH_BINS, VFH_LAYOUT, vfh, vfh_pair_features


def _cloud(rng, n=800):
    """Points on the visible half of an ellipsoid 1.5 m in front of the camera, normals outward."""
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    u[:, 2] = -np.abs(u[:, 2])  # the half facing the camera (−z)
    axes = np.array([0.15, 0.25, 0.1])
    pts = u * axes + (0.2, -0.1, 1.5)
    normals = u / axes
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return pts, normals


def _rigid(T, pts, normals):
    return transform_points(T, pts), normals @ T[:3, :3].T


def test_layout_and_sums(rng):
    assert VFH_LAYOUT == (45, 45, 45, 45, 128) and VFH_BINS == 308
    h = vfh(*_cloud(rng))
    assert h.shape == (308,)
    edges = np.cumsum((0, *VFH_LAYOUT))
    for a, b in itertools.pairwise(edges):
        assert h[a:b].sum() == pytest.approx(100.0)
    raw = vfh(*_cloud(np.random.default_rng(1)), normalize_bins=False)
    assert raw[:45].sum() == 800


def test_invariant_to_rotation_about_the_viewing_axis(rng):
    pts, nrm = _cloud(rng)
    h = vfh(pts, nrm)
    for angle in (0.3, 1.7, np.pi):
        T = transform_from_rotvec((0.0, 0.0, angle))
        assert np.allclose(vfh(*_rigid(T, pts, nrm)), h, atol=1e-9)


def test_invariant_to_a_rigid_motion_of_cloud_and_viewpoint(rng):
    pts, nrm = _cloud(rng)
    h = vfh(pts, nrm)
    T = transform_from_rotvec((0.4, -0.2, 0.9), (1.0, -2.0, 0.5))
    p2, n2 = _rigid(T, pts, nrm)
    assert np.allclose(vfh(p2, n2, viewpoint=T[:3, 3]), h, atol=1e-9)
    # Translation alone (the viewpoint moves with it) and point order change nothing.
    shift = np.array([0.3, 0.2, -0.4])
    perm = rng.permutation(len(pts))
    assert np.allclose(vfh(pts[perm] + shift, nrm[perm], viewpoint=shift), h, atol=1e-9)


def test_viewpoint_component_sees_the_side(rng):
    """Turning the object about a vertical axis (not the viewing axis) changes the histogram."""
    pts, nrm = _cloud(rng)
    c = pts.mean(axis=0)
    T = transform_from_rotvec((0.0, 1.0, 0.0), c) @ transform_from_rotvec((0.0, 0.0, 0.0), -c)
    p2, n2 = _rigid(T, pts, nrm)
    assert np.abs(vfh(p2, n2) - vfh(pts, nrm)).sum() > 10


def test_distance_component_in_centimetres():
    pts = np.array([[0.0, 0.0, 1.0], [0.1, 0.0, 1.0], [-0.1, 0.0, 1.0]])
    nrm = np.tile([0.0, 0.0, -1.0], (3, 1))
    h = vfh(pts, nrm, normalize_bins=False)
    d = h[135:180]
    assert d[0] == 1 and d[10] == 2  # centroid at 0 cm, two points at 10 cm
    hn = vfh(pts, nrm, normalize_bins=False, normalize_distances=True)
    assert hn[135 + 44] == 2


def test_pair_features_of_a_known_pair():
    # Source at the origin with normal +z, target 1 m along +x with normal tilted 90° to +x.
    f = vfh_pair_features([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [[1.0, 0.0, 0.0]], [[1.0, 0.0, 0.0]])[0]
    # |n_t · d| = 1 > |n_s · d| = 0: the target becomes the source; f4 is the distance.
    assert f[3] == pytest.approx(1.0)
    assert f[2] == pytest.approx(-1.0)


def test_bad_input(rng):
    pts, nrm = _cloud(rng, 20)
    with pytest.raises(InputError, match="normals are required"):
        vfh(pts, None)
    with pytest.raises(InputError, match="cluster is empty"):
        vfh(np.zeros((0, 3)), np.zeros((0, 3)))
    with pytest.raises(InputError, match="normals must have the points' shape"):
        vfh(pts, nrm[:5])
    with pytest.raises(InputError, match="normals must be non-zero"):
        vfh(pts, np.zeros_like(nrm))


def test_pair_features_refuse_sources_that_do_not_pair_up(rng):
    # A source of neither one point nor one per target raised NumPy's broadcast ValueError.
    pts, nrm = _cloud(rng, 20)
    with pytest.raises(
        InputError, match=r"p_source must have shape \(3,\) .* or \(20, 3\) like p_target; got \(5, 3\)"
    ):
        vfh_pair_features(pts[:5], nrm[:5], pts, nrm)
    with pytest.raises(InputError, match=r"n_source must have shape .*got \(10, 3\)"):
        vfh_pair_features(pts[0], nrm[:10], pts, nrm)
    with pytest.raises(InputError, match="p_target must be finite"):
        vfh_pair_features(pts[0], nrm[0], np.full((2, 3), np.nan), nrm[:2])
    one = vfh_pair_features(pts[0], nrm[0], pts, nrm)
    assert np.array_equal(
        one, vfh_pair_features(np.tile(pts[0], (20, 1)), np.tile(nrm[0], (20, 1)), pts, nrm)
    )
