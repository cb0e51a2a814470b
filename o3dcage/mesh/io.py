"""Reading and writing meshes and point clouds; every write is atomic.

Open3D does the format work. It returns an empty mesh instead of raising when
it cannot read a file, so every read checks what came back and names the
problem in an :class:`~o3dcage.errors.InvalidMeshError`.
"""
from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from o3dcage.errors import ConfigError, InvalidMeshError

MESH_SUFFIXES = (".obj", ".ply", ".off", ".stl", ".glb", ".gltf")


@contextlib.contextmanager
def _quiet_open3d() -> Iterator[Any]:
    """Silence Open3D's warnings (and its C readers' stderr) for the duration."""
    import open3d as o3d

    with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
        try:
            saved = os.dup(2)
        except OSError:  # no usable stderr descriptor
            yield o3d
            return
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, 2)
            yield o3d
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            os.close(devnull)


def read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Parse the geometry of a Wavefront OBJ: ``v`` records and ``f`` polygons.

    Texture/normal indices are ignored, negative (relative) indices resolved,
    polygons fan-triangulated. Returns ``(vertices (n, 3) float64, faces (m, 3)
    int64)``; raises InvalidMeshError on malformed records.
    """
    vertices: list[list[float]] = []
    faces: list[tuple[int, int, int]] = []
    with open(path, "rb") as fh:
        lines = fh.readlines()
    truncated = bool(lines) and not lines[-1].endswith(b"\n")
    for number, raw in enumerate(lines, start=1):
        try:
            _parse_obj_line(raw, number, path, vertices, faces)
        except InvalidMeshError:
            if truncated and number == len(lines):
                raise InvalidMeshError(
                    f"{path}: file ends inside a record at line {number}: truncated "
                    f"({len(vertices)} vertices, {len(faces)} triangles read before it)",
                    path=str(path), line=number, vertices=len(vertices), faces=len(faces),
                ) from None
            raise
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    return v, f


def _parse_obj_line(
    raw: bytes, number: int, path: Path, vertices: list[list[float]], faces: list[tuple[int, int, int]]
) -> None:
    """Append the geometry of one OBJ line to ``vertices`` / ``faces``."""
    line = raw.split(b"#", 1)[0].strip()
    if line.startswith(b"v ") or line.startswith(b"v\t"):
        parts = line.split()[1:4]
        try:
            xyz = [float(x) for x in parts]
        except ValueError:
            raise InvalidMeshError(
                f"{path}: line {number}: malformed vertex record", path=str(path), line=number
            ) from None
        if len(xyz) != 3:
            raise InvalidMeshError(
                f"{path}: line {number}: vertex record has {len(xyz)} coordinates, expected 3",
                path=str(path),
                line=number,
            )
        vertices.append(xyz)
    elif line.startswith(b"f ") or line.startswith(b"f\t"):
        try:
            idx = [int(tok.split(b"/", 1)[0]) for tok in line.split()[1:]]
        except ValueError:
            raise InvalidMeshError(
                f"{path}: line {number}: malformed face record", path=str(path), line=number
            ) from None
        if len(idx) < 3:
            raise InvalidMeshError(
                f"{path}: line {number}: face has {len(idx)} vertices", path=str(path), line=number
            )
        count = len(vertices)
        idx = [i - 1 if i > 0 else count + i for i in idx]
        faces.extend((idx[0], idx[k], idx[k + 1]) for k in range(1, len(idx) - 1))


def read_mesh(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Read a triangle mesh file.

    Returns ``(vertices (n, 3) float64, faces (m, 3) int64)`` exactly as stored
    (polygons triangulated by the loader; no validation).  A GLB/glTF scene is
    flattened by Open3D's reader: every mesh of every node, each placed by the
    product of its node's transforms (matrix or translation, rotation, scale)
    down from the root (it may merge vertices at identical positions).  FBX is refused.
    Raises InvalidMeshError for a missing, empty or unreadable file and for a
    file with vertices but no faces.
    """
    p = Path(path)
    if not p.exists():
        if p.is_symlink():
            raise InvalidMeshError(f"{p}: symbolic link to a missing file or in a loop of links", path=str(p))
        raise InvalidMeshError(f"{p}: file not found", path=str(p))
    if p.is_dir():
        raise InvalidMeshError(f"{p}: is a directory, not a mesh file", path=str(p))
    suffix = p.suffix.lower()
    if suffix == ".fbx":
        raise InvalidMeshError(
            f"{p}: FBX is out of scope (a closed format without a permissive reader); "
            f"export the mesh as GLB/glTF or OBJ (e.g. from Blender) and pass that",
            path=str(p), format="fbx",
        )
    if suffix not in MESH_SUFFIXES:
        raise InvalidMeshError(
            f"{p}: unsupported format {suffix or '(none)'}; use one of {', '.join(MESH_SUFFIXES)}",
            path=str(p),
        )
    size = p.stat().st_size
    if size == 0:
        raise InvalidMeshError(f"{p}: file is empty (0 bytes)", path=str(p), size_bytes=0)
    if suffix == ".obj":
        # Open3D's OBJ reader rejects some valid files (e.g. pure quad meshes): parse it ourselves
        vertices, faces = read_obj(p)
    else:
        with _quiet_open3d() as o3d:
            mesh = o3d.io.read_triangle_mesh(str(p), enable_post_processing=False, print_progress=False)
        vertices = np.asarray(mesh.vertices, dtype=np.float64)
        faces = np.asarray(mesh.triangles, dtype=np.int64)
    if len(vertices) == 0:
        raise InvalidMeshError(
            f"{p}: unreadable as {suffix[1:].upper()} ({size} bytes, 0 vertices parsed)",
            path=str(p),
            size_bytes=size,
        )
    if len(faces) == 0:
        raise InvalidMeshError(
            f"{p}: {len(vertices)} vertices but 0 faces: a point cloud or a truncated file, not a surface",
            path=str(p),
            vertices=len(vertices),
        )
    return vertices, faces


def _atomic_write(path: Path, writer: Callable[[Path], None]) -> Path:
    """Write through ``writer(tmp_path)`` to a temp file beside ``path``, then rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        writer(tmp)
        if not tmp.exists() or tmp.stat().st_size == 0:
            raise OSError(f"writing {path} produced no data")
        # mkstemp creates 0600; give the file the mode a plain open() would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _check_not_input(path: Path, protected: tuple[Path, ...]) -> None:
    for other in protected:
        if other is not None and Path(other).exists() and path.exists() and os.path.samefile(path, other):
            raise ConfigError(f"refusing to overwrite the input file {other}")


def write_mesh(
    path: str | os.PathLike[str],
    vertices: np.ndarray,
    faces: np.ndarray,
    protect: tuple[Path, ...] = (),
) -> Path:
    """Write a triangle mesh atomically; the format follows the suffix.

    vertices: (n, 3) float64; faces: (m, 3) int. ``protect`` lists paths (the
    input) that must never be overwritten.
    """
    p = Path(path)
    if p.suffix.lower() not in MESH_SUFFIXES:
        raise ConfigError(f"cannot write {p}: unsupported format {p.suffix or '(none)'}")
    _check_not_input(p, protect)
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    suffix = p.suffix.lower()
    if suffix in (".obj", ".off"):
        # text formats written here with full double precision (round trip exact)

        def writer(tmp: Path) -> None:
            with open(tmp, "w", encoding="ascii") as fh:
                if suffix == ".off":
                    fh.write(f"OFF\n{len(v)} {len(f)} 0\n")
                    np.savetxt(fh, v, fmt="%.17g")
                    np.savetxt(fh, np.hstack([np.full((len(f), 1), 3), f]), fmt="%d")
                else:
                    fh.write("# o3dcage\n")
                    np.savetxt(fh, v, fmt="v %.17g %.17g %.17g")
                    np.savetxt(fh, f + 1, fmt="f %d %d %d")

        return _atomic_write(p, writer)

    if suffix == ".glb":
        return write_bytes(p, glb_bytes(v, f))

    import open3d as o3d

    mesh = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(np.array(v, dtype=np.float64, order="C", copy=True)),
        o3d.utility.Vector3iVector(np.array(f, dtype=np.int32, order="C", copy=True)),
    )
    if suffix in (".stl", ".glb", ".gltf"):
        mesh.compute_triangle_normals()
        mesh.compute_vertex_normals()

    def writer(tmp: Path) -> None:
        with _quiet_open3d() as o3dq:
            ok = o3dq.io.write_triangle_mesh(str(tmp), mesh, write_ascii=False)
        if not ok:
            raise OSError(f"Open3D could not write {p}")

    return _atomic_write(p, writer)


def glb_bytes(vertices: np.ndarray, faces: np.ndarray) -> bytes:
    """A binary glTF 2.0 file with one triangle mesh (float32 positions, uint32 indices).

    Written here because Open3D 0.20 writes GLB files that its own reader rejects.
    """
    import struct

    pos = np.ascontiguousarray(vertices, dtype="<f4")
    idx = np.ascontiguousarray(faces, dtype="<u4")
    pos_bytes, idx_bytes = pos.tobytes(), idx.tobytes()
    pad = (-len(pos_bytes)) % 4
    binary = pos_bytes + b"\0" * pad + idx_bytes
    binary += b"\0" * ((-len(binary)) % 4)
    doc = {
        "asset": {"version": "2.0", "generator": "o3dcage"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],
        "buffers": [{"byteLength": len(binary)}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": len(pos_bytes), "target": 34962},
            {"buffer": 0, "byteOffset": len(pos_bytes) + pad, "byteLength": len(idx_bytes), "target": 34963},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(pos), "type": "VEC3",
             "min": pos.min(axis=0).tolist(), "max": pos.max(axis=0).tolist()},
            {"bufferView": 1, "componentType": 5125, "count": int(idx.size), "type": "SCALAR"},
        ],
    }
    text = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    text += b" " * ((-len(text)) % 4)
    total = 12 + 8 + len(text) + 8 + len(binary)
    return (
        struct.pack("<4sII", b"glTF", 2, total)
        + struct.pack("<I4s", len(text), b"JSON") + text
        + struct.pack("<I4s", len(binary), b"BIN\0") + binary
    )


def write_points(
    path: str | os.PathLike[str],
    points: np.ndarray,
    colors: np.ndarray | None = None,
    edges: np.ndarray | None = None,
) -> Path:
    """Write points (k, 3) — optionally colours (k, 3) in [0, 1] and edges (e, 2) —
    as an ASCII PLY (vertices + edge elements), atomically."""
    pts = np.asarray(points, dtype=np.float64)
    e = np.zeros((0, 2), dtype=np.int64) if edges is None else np.asarray(edges, dtype=np.int64)

    def writer(tmp: Path) -> None:
        with open(tmp, "w", encoding="ascii") as fh:
            fh.write("ply\nformat ascii 1.0\n")
            fh.write(f"element vertex {len(pts)}\nproperty double x\nproperty double y\nproperty double z\n")
            if colors is not None:
                fh.write("property uchar red\nproperty uchar green\nproperty uchar blue\n")
            if len(e):
                fh.write(f"element edge {len(e)}\nproperty int vertex1\nproperty int vertex2\n")
            fh.write("end_header\n")
            if colors is not None:
                c = np.clip(np.asarray(colors) * 255.0, 0, 255).astype(np.int64)
                rows = np.hstack([pts, c])
                np.savetxt(fh, rows, fmt=["%.9g"] * 3 + ["%d"] * 3)
            else:
                np.savetxt(fh, pts, fmt="%.9g")
            if len(e):
                np.savetxt(fh, e, fmt="%d")

    return _atomic_write(Path(path), writer)


def write_npz(path: str | os.PathLike[str], **arrays: np.ndarray) -> Path:
    """Write a compressed ``.npz`` atomically."""

    def writer(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)

    return _atomic_write(Path(path), writer)


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write a UTF-8 text file atomically."""

    def writer(tmp: Path) -> None:
        tmp.write_text(text, encoding="utf-8")

    return _atomic_write(Path(path), writer)


def write_json(path: str | os.PathLike[str], data: Any) -> Path:
    """Write JSON (indented, NaN-free: non-finite floats become null) atomically."""
    return write_text(path, json.dumps(_json_safe(data), indent=2, sort_keys=False) + "\n")


def write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write a binary file atomically."""

    def writer(tmp: Path) -> None:
        tmp.write_bytes(data)

    return _atomic_write(Path(path), writer)


def _json_safe(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist())
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return f if np.isfinite(f) else None
    if hasattr(value, "value") and hasattr(value, "name") and not isinstance(value, (str, int)):
        return value.value  # Enum
    return value
