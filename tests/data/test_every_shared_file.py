"""Every file in ../shared/data loads through an mvrec reader: none is left unread.

The per-format tests check shapes, units and colours in detail; this one makes sure no file
kind is forgotten. A new kind of file in the data folder fails here until it gets a reader.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mvrec.data import (
    read_camera_json,
    read_depth_nyu,
    read_depth_png,
    read_depth_sun,
    read_depth_tum,
    read_mesh,
    read_pcd,
    read_pcl_calib_xml,
    read_ply,
    read_pnm,
    read_redwood_log,
    read_rgb,
    read_rgbd_match,
    read_scan_conf,
)

# documentation and checksums: text for people, not data
TEXT_FILES = {"PROVENANCE.md", "README_mOSD.md", "INDEX.md", "SHA256SUMS", "README"}


def _load(path: Path) -> object:
    name, suffix = path.name, path.suffix.lower()
    if suffix == ".pcd":
        return read_pcd(path)
    if suffix == ".ply":
        return read_ply(path)
    if suffix == ".obj":
        with pytest.warns(UserWarning, match="does not exist") if _texture_missing(path) else _no_warning():
            return read_mesh(path)
    if suffix == ".mtl":
        return path.with_suffix(".obj")  # read together with its OBJ
    if name.startswith("texture"):
        return read_rgb(path)  # an OBJ's texture image
    if suffix in (".jpg", ".ppm") or (suffix in (".png", ".tiff") and "color" in name.lower()):
        return read_rgb(path) if suffix != ".ppm" else read_pnm(path)
    if suffix in (".tiff",) and "rgb" in name:
        return read_rgb(path)
    if name == "TUM_depth.png":
        return read_depth_tum(path)
    if name == "SUN_depth.png":
        return read_depth_sun(path)
    if name == "NYU_depth.pgm":
        return read_depth_nyu(path)
    if suffix in (".png", ".tiff"):
        return read_depth_png(path)
    if suffix == ".log":
        return read_redwood_log(path)
    if suffix == ".match":
        return read_rgbd_match(path)
    if suffix == ".json":
        return read_camera_json(path)
    if suffix == ".xml":
        return read_pcl_calib_xml(path, size=(640, 480))  # the Kinect frames beside it
    if suffix == ".conf":
        return read_scan_conf(path)
    raise AssertionError(f"no mvrec reader for {path}: add one, or list it in TEXT_FILES if it is prose")


def _texture_missing(obj: Path) -> bool:
    mtl = obj.with_suffix(".mtl")
    if not mtl.exists():
        return False
    for line in mtl.read_text().splitlines():
        if line.strip().startswith("map_Kd"):
            return not (obj.parent / line.split(maxsplit=1)[1].strip()).exists()
    return False


class _no_warning:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> None:
        return None


def test_every_file_has_a_reader_and_loads(data_dir):
    files = sorted(p for p in data_dir.rglob("*") if p.is_file() and p.name not in TEXT_FILES)
    assert len(files) >= 85, f"expected the whole data set, found {len(files)} files under {data_dir}"
    loaded: dict[str, int] = {}
    for path in files:
        obj = _load(path)
        assert obj is not None
        if isinstance(obj, np.ndarray):
            assert obj.size > 0, path
        loaded[path.suffix] = loaded.get(path.suffix, 0) + 1
    assert loaded.get(".pcd") == 28 and loaded.get(".ply") == 14 and loaded.get(".obj") == 6
    # and the camera file agrees with its PROVENANCE
    cam = (
        data_dir / "open3d_rgbd_samples" / "synthetic_redwood_livingroom1_5frames" / "camera_primesense.json"
    )
    K = read_camera_json(cam)
    assert (K.fx, K.fy, K.cx, K.cy) == (525.0, 525.0, 319.5, 239.5)
    assert json.loads(cam.read_text())["width"] == K.width
