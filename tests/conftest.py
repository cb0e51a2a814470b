"""Shared test fixtures: shape builders and the optional ../shared/meshes set."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_MESHES = REPO.parent / "shared" / "meshes"


def shared_meshes() -> list[Path]:
    """Top-level mesh files of ../shared/meshes (empty when absent)."""
    if not SHARED_MESHES.is_dir():
        return []
    return sorted(p for p in SHARED_MESHES.iterdir() if p.suffix.lower() in {".obj", ".off", ".ply", ".stl", ".glb"})


def bad_meshes() -> list[Path]:
    bad = SHARED_MESHES / "bad"
    return sorted(bad.iterdir()) if bad.is_dir() else []


needs_shared = pytest.mark.skipif(not SHARED_MESHES.is_dir(), reason="../shared/meshes not present")


def manifold_arrays(m) -> tuple[np.ndarray, np.ndarray]:
    """manifold3d.Manifold -> ((n, 3) float64, (m, 3) int64)."""
    mesh = m.to_mesh64()
    return np.asarray(mesh.vert_properties)[:, :3].astype(np.float64), np.asarray(mesh.tri_verts).astype(np.int64)


def box_arrays(size=(1.0, 2.0, 3.0)) -> tuple[np.ndarray, np.ndarray]:
    import manifold3d as m3d

    return manifold_arrays(m3d.Manifold.cube(list(size), True))


def sphere_arrays(radius: float = 1.0, segments: int = 48) -> tuple[np.ndarray, np.ndarray]:
    import manifold3d as m3d

    return manifold_arrays(m3d.Manifold.sphere(radius, segments))


@pytest.fixture
def box():
    return box_arrays()


@pytest.fixture
def sphere():
    return sphere_arrays()
