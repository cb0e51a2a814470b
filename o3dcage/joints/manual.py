"""User-designated joints (the paper's manually chosen bending nodes).

``joints.points=[[x, y, z], ...]`` (and ``joints.extra``) are given in the
*input's own coordinates*; they are mapped to unit-sphere space with
``shape.normalization.to_unit``.  Their radius is left unknown (``nan``): the
snapping step gives each the skeleton radius where it lands.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from o3dcage.errors import ConfigError
from o3dcage.records import Normalization


def parse_points(points: Sequence[Any], key: str = "joints.points") -> np.ndarray:
    """A list of ``[x, y, z]`` -> (j, 3) float64; ConfigError naming ``key`` when malformed."""
    items = list(points) if points is not None else []
    if not items:
        return np.zeros((0, 3))
    try:
        arr = np.array([[float(c) for c in p] for p in items], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{key} must be a list of [x, y, z] numbers, got {items!r}") from exc
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ConfigError(f"{key} must be a list of [x, y, z] numbers, got {items!r}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{key} holds a non-finite coordinate: {items!r}")
    return arr


def manual_joints(
    points: Sequence[Any], normalization: Normalization, key: str = "joints.points"
) -> tuple[np.ndarray, np.ndarray]:
    """Input-coordinate points -> ((j, 3) float64 unit-space centres, (j,) float64 nan radii)."""
    arr = parse_points(points, key)
    return normalization.to_unit(arr).reshape(-1, 3), np.full(len(arr), np.nan)
