"""Triangle soups made of the procedural shapes: what real assets look like to a cage builder.

``make_soup_case(seed)`` poses a shape of family ``FAMILIES[seed % 7]`` and,
instead of uniting its parts, lists every part's closed surface as it is (the
parts overlap: the soup intersects itself).  Then, drawn from the seed:

- ``holes``: faces of some parts within a ball around one of their vertices are
  removed (open surfaces with boundary loops);
- ``shells``: some parts are listed twice, the copy slightly scaled about its
  centre and with its own vertices (near-coincident double layers);
- ``flipped``: some parts have their winding reversed (inconsistent orientation).

Deterministic: the same seed gives the same bytes.
"""
from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from .families import FAMILIES, GENERATORS, SEGMENTS
from .primitives import build_solids
from .rig import random_rotation


@dataclass(frozen=True, eq=False)
class SoupCase:
    """name; vertices (n, 3) float64 and faces (m, 3) int64 of the soup; family; defects: the
    changes applied beyond leaving the parts un-united (``holes``, ``shells``, ``flipped``)."""

    name: str
    vertices: np.ndarray
    faces: np.ndarray
    family: str
    defects: tuple[str, ...]


def make_soup_case(seed: int, segments: int | None = None) -> SoupCase:
    """The soup of ``seed`` (see the module docstring); segments: circular segments of the primitives."""
    family = FAMILIES[int(seed) % len(FAMILIES)]
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(b"soup")]))
    rig = GENERATORS[family](rng, 1.0)
    rig.transform(random_rotation(rng))
    solids = build_solids([p for _, p in rig.primitives()], SEGMENTS[family] if segments is None else segments)
    parts = [_arrays(s) for s in solids]
    defects = ["parts"]
    if rng.uniform() < 0.7:
        parts = [_holed(v, f, rng) if rng.uniform() < 0.5 else (v, f) for v, f in parts]
        defects.append("holes")
    if rng.uniform() < 0.5:
        parts = [p for v, f in parts for p in ([(v, f), _shell(v, f, rng)] if rng.uniform() < 0.4 else [(v, f)])]
        defects.append("shells")
    if rng.uniform() < 0.4:
        parts = [(v, f[:, ::-1]) if rng.uniform() < 0.3 else (v, f) for v, f in parts]
        defects.append("flipped")
    vertices, faces = _concatenate(parts)
    return SoupCase(name=f"soup_{family}_{int(seed):04d}", vertices=vertices, faces=faces, family=family,
                    defects=tuple(defects))


def _arrays(solid) -> tuple[np.ndarray, np.ndarray]:
    mesh = solid.to_mesh64()
    return (np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3].copy(),
            np.asarray(mesh.tri_verts, dtype=np.int64).reshape(-1, 3))


def _holed(v: np.ndarray, f: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Faces whose centroid lies within a ball (radius 0.15-0.4 of the part's size) around a
    random vertex removed; the part keeps at least half of its faces."""
    size = float(np.linalg.norm(np.ptp(v, axis=0)))
    centre = v[int(rng.integers(len(v)))]
    radius = float(rng.uniform(0.15, 0.4)) * size
    keep = np.linalg.norm(v[f].mean(axis=1) - centre, axis=1) > radius
    return (v, f[keep]) if keep.sum() >= len(f) // 2 else (v, f)


def _shell(v: np.ndarray, f: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A copy of the part scaled by 0.98-1.02 about its centroid."""
    centre = v.mean(axis=0)
    return centre + (v - centre) * float(rng.uniform(0.98, 1.02)), f.copy()


def _concatenate(parts: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    offsets = np.cumsum([0] + [len(v) for v, _ in parts[:-1]])
    vertices = np.vstack([v for v, _ in parts])
    faces = np.vstack([f + o for (_, f), o in zip(parts, offsets)])
    return vertices, faces.astype(np.int64)
