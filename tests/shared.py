"""The optional mesh set ``../shared/meshes`` beside the checkout.

Tests that read it carry the ``shared`` marker; the conftest skips them when
the folder is absent.
"""
from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_MESHES = REPO.parent / "shared" / "meshes"
MESH_SUFFIXES = {".obj", ".off", ".ply", ".stl", ".glb"}

#: the ``shared`` marker under the name the tests used for it
needs_shared = pytest.mark.shared


def shared_meshes() -> list[Path]:
    """Top-level mesh files of ../shared/meshes (empty when absent)."""
    if not SHARED_MESHES.is_dir():
        return []
    return sorted(p for p in SHARED_MESHES.iterdir() if p.suffix.lower() in MESH_SUFFIXES)


def bad_meshes() -> list[Path]:
    """Files of ../shared/meshes/bad, the malformed inputs (empty when absent)."""
    bad = SHARED_MESHES / "bad"
    return sorted(bad.iterdir()) if bad.is_dir() else []
