"""Odd and hostile input files, written on demand, for the robustness tests and
``scripts/check_inputs.py``.

Each :class:`InputCase` is one file (or path) that a batch of user assets may hold, with what
o3dcage must do with it: build a verified cage (``cage``), or refuse it with exit 2 and one line
naming the measured defect (``refuse``); ``either`` where both are right (a repair may or may not
succeed).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from o3dcage.mesh.io import write_mesh
from o3dcage.testing.analytic_shapes import box_arrays, sphere_arrays


@dataclass(frozen=True, slots=True)
class InputCase:
    """name: what the case is; group: paths | content | scale and shape | reader;
    path: the file; expect: ``cage``, ``refuse`` or ``either``."""

    name: str
    group: str
    path: Path
    expect: str


def _obj_text(vertices: np.ndarray, face_lines: list[str]) -> str:
    rows = [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in vertices]
    return "\n".join(rows + face_lines) + "\n"


def _cube_vertices() -> np.ndarray:
    return np.array([[x, y, z] for x in (0.0, 1.0) for y in (0.0, 1.0) for z in (0.0, 1.0)])


#: the six faces of :func:`_cube_vertices` as outward quads (1-based)
CUBE_QUADS = ["f 1 2 4 3", "f 5 7 8 6", "f 1 5 6 2", "f 3 4 8 7", "f 1 3 7 5", "f 2 6 8 4"]


def _path_cases(folder: Path) -> list[InputCase]:
    empty = folder / "empty.obj"
    empty.write_bytes(b"")
    directory = folder / "a_folder.obj"
    directory.mkdir()
    spaced = folder / "name with spaces ÆØÅ 模型.obj"
    write_mesh(spaced, *sphere_arrays(1.0, 16))
    loop_a, loop_b = folder / "loop_a.obj", folder / "loop_b.obj"
    os.symlink(loop_b, loop_a)
    os.symlink(loop_a, loop_b)
    return [
        InputCase("empty file", "paths", empty, "refuse"),
        InputCase("a directory", "paths", directory, "refuse"),
        InputCase("missing path", "paths", folder / "not_there.obj", "refuse"),
        InputCase("spaces and non-ASCII in the name", "paths", spaced, "cage"),
        InputCase("symlink loop", "paths", loop_a, "refuse"),
    ]


def _content_cases(folder: Path) -> list[InputCase]:
    rng = np.random.default_rng(0)
    garbage = folder / "garbage.ply"
    garbage.write_bytes(rng.integers(0, 256, 4096, dtype=np.uint8).tobytes())
    cube = _cube_vertices()
    texts = {
        "points.obj": _obj_text(cube, []),
        "one_triangle.obj": _obj_text(cube[:3], ["f 1 2 3"]),
        "nan.obj": _obj_text(np.vstack([cube[:7], [[np.nan, 0.0, 1.0]]]), CUBE_QUADS),
        "inf.obj": _obj_text(np.vstack([cube[:7], [[np.inf, 0.0, 1.0]]]), CUBE_QUADS),
        "index_out_of_range.obj": _obj_text(cube, CUBE_QUADS[:5] + ["f 2 6 8 40"]),
        "negative_index_out_of_range.obj": _obj_text(cube, CUBE_QUADS[:5] + ["f 2 6 8 -40"]),
        "duplicate_faces.obj": _obj_text(cube, CUBE_QUADS + CUBE_QUADS[:2]),
    }
    for name, text in texts.items():
        (folder / name).write_text(text)
    flat = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=np.float64)
    write_mesh(folder / "flat_closed.off", flat, np.array([[0, 1, 2], [0, 2, 3], [0, 2, 1], [0, 3, 2]]))
    return [
        InputCase("binary garbage", "content", garbage, "refuse"),
        InputCase("point cloud without faces", "content", folder / "points.obj", "refuse"),
        InputCase("one triangle", "content", folder / "one_triangle.obj", "refuse"),
        InputCase("flat closed mesh of zero volume", "content", folder / "flat_closed.off", "refuse"),
        InputCase("NaN coordinate", "content", folder / "nan.obj", "refuse"),
        InputCase("Inf coordinate", "content", folder / "inf.obj", "refuse"),
        InputCase("face index out of range", "content", folder / "index_out_of_range.obj", "refuse"),
        InputCase("negative index out of range", "content", folder / "negative_index_out_of_range.obj", "refuse"),
        InputCase("duplicate faces", "content", folder / "duplicate_faces.obj", "cage"),
    ]


def _scaled(folder: Path, name: str, scale: float) -> Path:
    v, f = sphere_arrays(1.0, 16)
    return write_mesh(folder / name, v * scale, f)


def _needles(folder: Path) -> Path:
    """A box 100 times longer than wide: its long sides are needle triangles."""
    v, f = box_arrays((100.0, 1.0, 1.0))
    return write_mesh(folder / "needle_box.obj", v, f)


def _slivers(folder: Path) -> Path:
    """A sphere whose equator is split into a ring of sliver triangles 1e-7 wide."""
    v, f = sphere_arrays(1.0, 24)
    v = v.copy()
    v[np.abs(v[:, 1]) < 0.07, 1] *= 1e-6
    return write_mesh(folder / "sliver_ring.obj", v, f)


def _components(folder: Path, name: str, second_center: tuple[float, float, float], radius: float) -> Path:
    v1, f1 = sphere_arrays(1.0, 20)
    v2, f2 = sphere_arrays(radius, 20)
    v = np.vstack([v1, v2 + np.asarray(second_center)])
    return write_mesh(folder / name, v, np.vstack([f1, f2 + len(v1)]))


def _self_intersecting(folder: Path) -> Path:
    """One closed surface through itself: a sphere whose top cap is pushed out through its bottom."""
    v, f = sphere_arrays(1.0, 24)
    v = v.copy()
    v[v[:, 2] > 0.6, 2] -= 2.0
    return write_mesh(folder / "self_intersecting.obj", v, f)


def _scale_cases(folder: Path) -> list[InputCase]:
    return [
        InputCase("coordinates at the 1e-9 scale", "scale and shape", _scaled(folder, "tiny.obj", 1e-9), "cage"),
        InputCase("coordinates at the 1e9 scale", "scale and shape", _scaled(folder, "huge.obj", 1e9), "cage"),
        InputCase("needle triangles", "scale and shape", _needles(folder), "cage"),
        InputCase("sliver triangles", "scale and shape", _slivers(folder), "cage"),
        InputCase("nested components", "scale and shape",
                  _components(folder, "nested.obj", (0.1, 0.0, 0.0), 0.3), "cage"),
        InputCase("overlapping components", "scale and shape",
                  _components(folder, "overlapping.obj", (1.2, 0.0, 0.0), 0.8), "cage"),
        InputCase("self-intersecting closed mesh", "scale and shape", _self_intersecting(folder), "either"),
    ]


def _reader_cases(folder: Path) -> list[InputCase]:
    cube = _cube_vertices()
    pentagon_prism = np.array([[np.cos(a), np.sin(a), z] for z in (0.0, 1.0)
                               for a in np.linspace(0, 2 * np.pi, 5, endpoint=False)])
    ngon_faces = ["f 5 4 3 2 1", "f 6 7 8 9 10"] + [f"f {k + 1} {(k + 1) % 5 + 1} {(k + 1) % 5 + 6} {k + 6}"
                                                    for k in range(5)]
    slashes = [" ".join(f"{int(tok)}//{int(tok)}" for tok in q.split()[1:]) for q in CUBE_QUADS]
    negative = [" ".join(str(int(tok) - 9) for tok in q.split()[1:]) for q in CUBE_QUADS]
    normals = "\n".join(f"vn {x} {y} {z}" for x, y, z in cube - 0.5)
    texts: dict[str, str] = {
        "quads.obj": _obj_text(cube, CUBE_QUADS),
        "ngons.obj": _obj_text(pentagon_prism, ngon_faces),
        "v_vn.obj": _obj_text(cube, []) + normals + "\n" + "\n".join(f"f {s}" for s in slashes) + "\n",
        "negative_indices.obj": _obj_text(cube, [f"f {s}" for s in negative]),
    }
    for name, text in texts.items():
        (folder / name).write_text(text)
    return [
        InputCase("OBJ with quads", "reader", folder / "quads.obj", "cage"),
        InputCase("OBJ with n-gons", "reader", folder / "ngons.obj", "cage"),
        InputCase("OBJ with v//vn faces", "reader", folder / "v_vn.obj", "cage"),
        InputCase("OBJ with negative (relative) indices", "reader", folder / "negative_indices.obj", "cage"),
    ]


#: the groups of cases, in the order the table lists them
CASE_WRITERS: tuple[Callable[[Path], list[InputCase]], ...] = (
    _path_cases, _content_cases, _scale_cases, _reader_cases,
)


def write_cases(folder: Path) -> list[InputCase]:
    """Write every case into ``folder`` (created; it must be empty) and list them."""
    folder.mkdir(parents=True, exist_ok=True)
    if any(folder.iterdir()):
        raise FileExistsError(f"{folder} is not empty")
    return [case for writer in CASE_WRITERS for case in writer(folder)]
