"""The separating-axis triangle test vectorised over pairs in numpy: the
reference that o3dcage.geometry.intersect's compiled kernel is checked against
(it computes the same floats)."""
from __future__ import annotations

import numpy as np


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((..., 3) unit vectors, zeros where the length is <= 1e-12; (...,) validity)."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(n > 1e-12, v / np.maximum(n, 1e-300), 0.0), n[..., 0] > 1e-12


def overlap(a: np.ndarray, b: np.ndarray, axes: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """(k, x) penetration min(maxA - minB, maxB - minA) of triangles a, b (k, 3, 3)
    along axes (k, x, 3); +inf on invalid axes."""
    amax, amin = span(a, axes)
    bmax, bmin = span(b, axes)
    return np.where(valid, np.minimum(amax - bmin, bmax - amin), np.inf)


def span(t: np.ndarray, axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((k, x), (k, x)) largest and smallest corner projections, each corner's
    dot product summed x, y, z in that order (an einsum may round touching
    pairs, penetration 0, to +-1 ulp the other way)."""
    x0, x1, x2 = axes[..., 0], axes[..., 1], axes[..., 2]
    p0, p1, p2 = (t[:, c, 0, None] * x0 + t[:, c, 1, None] * x1 + t[:, c, 2, None] * x2 for c in range(3))
    return np.maximum(np.maximum(p0, p1), p2), np.minimum(np.minimum(p0, p1), p2)


def pairs_intersect(a: np.ndarray, b: np.ndarray, eps: float) -> np.ndarray:
    """(k,) bool: every valid axis of the eleven (two face normals, nine edge
    crosses) penetrates by more than eps; coplanar pairs (normals parallel
    within 1e-9, gap <= eps) by the six in-plane edge normals instead."""
    ea, eb = a[:, [1, 2, 0]] - a, b[:, [1, 2, 0]] - b
    na, va = unit(cross(ea[:, 0], ea[:, 1]))
    nb, vb = unit(cross(eb[:, 0], eb[:, 1]))
    cu, cv = unit(cross(ea[:, :, None, :], eb[:, None, :, :]).reshape(len(a), 9, 3))
    axes = np.concatenate([na[:, None], nb[:, None], cu], axis=1)
    valid = np.concatenate([va[:, None], vb[:, None], cv], axis=1)
    crossing = overlap(a, b, axes, valid).min(axis=1) > eps
    parallel = np.abs(np.einsum("kd,kd->k", na, nb)) > 1.0 - 1e-9
    gap = np.abs(np.einsum("kd,kd->k", b[:, 0] - a[:, 0], na))
    coplanar = parallel & (gap <= eps) & va & vb
    if np.any(coplanar):
        nc = na[coplanar]
        in_plane = np.concatenate([cross(nc[:, None, :], ea[coplanar]), cross(nc[:, None, :], eb[coplanar])], axis=1)
        ipu, ipv = unit(in_plane)
        crossing[coplanar] = overlap(a[coplanar], b[coplanar], ipu, ipv).min(axis=1) > eps
    return crossing


def random_pairs(k: int, seed: int, scale: float, share: float, flat: float, degenerate: float):
    """((k, 3, 3), (k, 3, 3), (k,) flat mask) random triangle pairs: b near a
    (``scale``), sharing a corner with probability ``share``, both flattened
    onto z = 0 with ``flat``, b's last corner on its second with ``degenerate``."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(k, 3, 3))
    b = a + rng.normal(scale=scale, size=(k, 3, 3))
    shared = rng.random(k) < share
    b[shared, 0] = a[shared, 0]
    planar = rng.random(k) < flat
    a[planar, :, 2] = 0.0
    b[planar, :, 2] = 0.0
    bad = rng.random(k) < degenerate
    b[bad, 2] = b[bad, 1]
    return a, b, planar
