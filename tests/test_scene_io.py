"""GLB scenes: several meshes under a node hierarchy are flattened with their transforms; FBX
is refused with one line."""
from __future__ import annotations

import json
import struct
import subprocess
import sys

import numpy as np
import pytest

from o3dcage.errors import InvalidMeshError
from o3dcage.mesh.io import read_mesh

#: a tetrahedron: vertices (4, 3) and outward faces (4, 3)
TET_V = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
TET_F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def _glb(meshes: list[tuple[np.ndarray, np.ndarray]], nodes: list[dict], roots: list[int]) -> bytes:
    """A binary glTF 2.0 file: one primitive per mesh (float32 positions, uint32 indices)."""
    binary, views, accessors, mesh_defs = b"", [], [], []
    for vertices, faces in meshes:
        for data in (np.ascontiguousarray(vertices, "<f4").tobytes(), np.ascontiguousarray(faces, "<u4").tobytes()):
            views.append({"buffer": 0, "byteOffset": len(binary), "byteLength": len(data)})
            binary += data + b"\0" * ((-len(data)) % 4)
        accessors.append({"bufferView": len(views) - 2, "componentType": 5126, "count": len(vertices),
                          "type": "VEC3", "min": vertices.min(0).tolist(), "max": vertices.max(0).tolist()})
        accessors.append({"bufferView": len(views) - 1, "componentType": 5125, "count": int(faces.size),
                          "type": "SCALAR"})
        mesh_defs.append({"primitives": [{"attributes": {"POSITION": len(accessors) - 2},
                                          "indices": len(accessors) - 1, "mode": 4}]})
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": roots}], "nodes": nodes,
           "meshes": mesh_defs, "buffers": [{"byteLength": len(binary)}], "bufferViews": views,
           "accessors": accessors}
    text = json.dumps(doc).encode()
    text += b" " * ((-len(text)) % 4)
    return (struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(text) + 8 + len(binary))
            + struct.pack("<I4s", len(text), b"JSON") + text + struct.pack("<I4s", len(binary), b"BIN\0") + binary)


def _node_matrix(node: dict) -> np.ndarray:
    """(4, 4) local transform of a glTF node: its matrix (column-major) or T * R * S."""
    if "matrix" in node:
        return np.asarray(node["matrix"], dtype=np.float64).reshape(4, 4).T
    x, y, z, w = node.get("rotation", [0.0, 0.0, 0.0, 1.0])
    rotation = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    out = np.eye(4)
    out[:3, :3] = rotation * np.asarray(node.get("scale", [1.0, 1.0, 1.0]))[None, :]
    out[:3, 3] = node.get("translation", [0.0, 0.0, 0.0])
    return out


def test_glb_scene_is_flattened_with_the_node_transforms(tmp_path):
    half = np.sqrt(0.5)
    turn = np.eye(4)
    turn[:3, :3] = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]  # 90 degrees about y
    turn[:3, 3] = [0.0, 0.0, -7.0]
    nodes = [
        {"children": [1, 2], "translation": [10.0, 0.0, 0.0], "rotation": [0.0, 0.0, half, half]},
        {"mesh": 0, "scale": [2.0, 2.0, 2.0]},
        {"mesh": 1, "translation": [0.0, 5.0, 0.0], "children": [3]},
        {"mesh": 0, "matrix": turn.T.ravel().tolist()},
    ]
    small = (TET_V * 0.5 + [0.1, 0.2, 0.3], TET_F)
    path = tmp_path / "scene.glb"
    path.write_bytes(_glb([(TET_V, TET_F), small], nodes, [0]))
    vertices, faces = read_mesh(path)

    world = {0: _node_matrix(nodes[0])}
    world[1] = world[0] @ _node_matrix(nodes[1])
    world[2] = world[0] @ _node_matrix(nodes[2])
    world[3] = world[2] @ _node_matrix(nodes[3])
    expected = []
    for node, (mv, mf) in ((1, (TET_V, TET_F)), (2, small), (3, (TET_V, TET_F))):
        placed = mv @ world[node][:3, :3].T + world[node][:3, 3]
        expected.append(placed[mf])
    expected_tris = np.concatenate(expected)
    got_tris = vertices[faces]
    assert len(faces) == 12
    # the same triangles (as sets of corners, in any order)
    key = lambda tris: sorted(tuple(np.round(sorted(map(tuple, t)), 5).ravel()) for t in tris)  # noqa: E731
    assert key(got_tris) == key(expected_tris)


def test_fbx_is_refused_in_one_line(tmp_path):
    path = tmp_path / "character.fbx"
    path.write_bytes(b"Kaydara FBX Binary  \x00\x1a\x00" + b"\x00" * 64)
    with pytest.raises(InvalidMeshError, match="FBX is out of scope"):
        read_mesh(path)
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "o3dcage.apps.cli", f"input={path}", f"output.dir={out}"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "FBX is out of scope" in lines[0] and "Traceback" not in r.stderr
    assert not list(out.glob("cage*"))
