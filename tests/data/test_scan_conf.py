import numpy as np
import pytest
from scipy.spatial import cKDTree

from mvrec.data import read_ply_cloud, read_ply_mesh, read_scan_conf
from mvrec.errors import InputError
from mvrec.geometry import transform_points


@pytest.mark.data
def test_bunny_scans_land_on_the_reconstruction(data_dir):
    root = data_dir / "stanford_bunny_scans"
    conf = read_scan_conf(root / "data" / "bun.conf")
    assert len(conf.T_world_scan) == 10
    mesh = read_ply_mesh(root / "reconstruction" / "bun_zipper.ply")
    tree = cKDTree(mesh.vertices)
    for name, T in conf.T_world_scan.items():
        cloud = read_ply_cloud(conf.path_of(name)).finite()
        pts = transform_points(T, cloud.points[::20])
        d, _ = tree.query(pts)
        # PROVENANCE: median nearest-neighbour distance 0.52-0.57 mm with the right convention
        assert np.median(d) < 0.0008, f"{name}: median {np.median(d) * 1000:.2f} mm"


def test_bad_conf(tmp_path):
    p = tmp_path / "x.conf"
    p.write_text("bmesh a.ply 0 0 0 0 0 0\n")
    with pytest.raises(InputError, match=r"x\.conf.*line 1"):
        read_scan_conf(p)
    p.write_text("camera 0 0 0 0 0 0 1\n")
    with pytest.raises(InputError, match="registers no scan"):
        read_scan_conf(p)
    p.write_text("bmesh a.ply 0 0 nan 0 0 0 1\n")
    with pytest.raises(InputError, match="finite"):
        read_scan_conf(p)


def test_a_scan_registered_twice_is_refused(tmp_path):
    # the second pose silently replaced the first: which one is right cannot be told
    p = tmp_path / "twice.conf"
    p.write_text("bmesh a.ply 0 0 0 0 0 0 1\nbmesh b.ply 0 0 0 0 0 0 1\nbmesh a.ply 1 0 0 0 0 0 1\n")
    with pytest.raises(
        InputError, match=r"twice\.conf.*line 3: scan 'a\.ply' is registered a second time \(line 1"
    ):
        read_scan_conf(p)
