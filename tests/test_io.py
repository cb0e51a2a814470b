"""Mesh I/O round trips in every format, atomic writes, unreadable inputs."""
from __future__ import annotations

import numpy as np
import pytest
from o3dcage.testing.analytic_shapes import box_arrays

from o3dcage.errors import ConfigError, InvalidMeshError
from o3dcage.mesh.io import MESH_SUFFIXES, read_mesh, write_json, write_mesh
from o3dcage.records import mesh_volume
from o3dcage.mesh.shape import make_shape


@pytest.mark.parametrize("suffix", MESH_SUFFIXES)
def test_round_trip_every_format(tmp_path, suffix):
    v, f = box_arrays((1.0, 2.0, 3.0))
    path = write_mesh(tmp_path / f"box{suffix}", v, f)
    rv, rf = read_mesh(path)
    shape = make_shape(rv, rf)  # welds per-face vertices some formats (STL) write
    assert len(shape.faces) == len(f)
    volume = shape.volume * shape.normalization.scale**3
    assert volume == pytest.approx(6.0, rel=1e-5)
    back = shape.input_vertices()
    assert np.allclose(back.min(axis=0), v.min(axis=0), atol=1e-5)
    assert np.allclose(back.max(axis=0), v.max(axis=0), atol=1e-5)


def test_obj_reader_handles_quads_and_negative_indices(tmp_path):
    text = "\n".join(
        ["v 0 0 0", "v 1 0 0", "v 1 1 0", "v 0 1 0", "v 0 0 1", "v 1 0 1", "v 1 1 1", "v 0 1 1",
         "f -8/1/1 -5 -6 -7",  # bottom quad, relative indices, with texture/normal refs
         "f 5 6 7 8", "f 1 2 6 5", "f 2 3 7 6", "f 3 4 8 7", "f 4 1 5 8"]
    )
    p = tmp_path / "cube.obj"
    p.write_text(text)
    v, f = read_mesh(p)
    assert v.shape == (8, 3) and f.shape == (12, 3)
    assert abs(mesh_volume(v, f)) == pytest.approx(1.0)


def test_missing_empty_garbage_and_pointcloud(tmp_path):
    with pytest.raises(InvalidMeshError, match="file not found"):
        read_mesh(tmp_path / "nope.obj")
    (tmp_path / "empty.obj").write_bytes(b"")
    with pytest.raises(InvalidMeshError, match="empty"):
        read_mesh(tmp_path / "empty.obj")
    (tmp_path / "junk.ply").write_bytes(bytes(range(256)) * 4)
    with pytest.raises(InvalidMeshError, match="unreadable"):
        read_mesh(tmp_path / "junk.ply")
    (tmp_path / "cloud.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    with pytest.raises(InvalidMeshError, match="0 faces"):
        read_mesh(tmp_path / "cloud.obj")
    (tmp_path / "cut.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1")
    with pytest.raises(InvalidMeshError, match="line 3"):
        read_mesh(tmp_path / "cut.obj")
    (tmp_path / "mesh.xyz").write_text("0 0 0\n")
    with pytest.raises(InvalidMeshError, match="unsupported format"):
        read_mesh(tmp_path / "mesh.xyz")


def test_atomic_write_leaves_no_temp_and_refuses_input(tmp_path):
    v, f = box_arrays()
    target = write_mesh(tmp_path / "cage.obj", v, f)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cage.obj"]
    with pytest.raises(ConfigError, match="overwrite the input"):
        write_mesh(target, v, f, protect=(target,))
    write_json(tmp_path / "r.json", {"x": float("nan"), "y": np.float32(2.5), "z": np.arange(2)})
    assert (tmp_path / "r.json").read_text().split() == ["{", '"x":', "null,", '"y":', "2.5,", '"z":', "[", "0,", "1", "]", "}"]


def test_atomic_write_gives_normal_permissions(tmp_path):
    import os
    import stat

    v, f = box_arrays()
    path = write_mesh(tmp_path / "cage.off", v, f)
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask
