"""Best rigid fit of one point set onto another (Kabsch / Procrustes)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False, slots=True)
class RigidFit:
    """x -> rotation @ x + translation minimising Σ |fit(src) - dst|².

    rotation: (3, 3) float64, det +1; translation: (3,) float64;
    rms: float, root mean square residual of the fit.
    """

    rotation: np.ndarray
    translation: np.ndarray
    rms: float

    @property
    def angle_deg(self) -> float:
        """Rotation angle in degrees, [0, 180] (atan2 of the axial vector and the trace)."""
        return rotation_angle_deg(self.rotation)


def rotation_angle_deg(rotation: np.ndarray) -> float:
    """Angle in degrees of a (3, 3) rotation, accurate near 0 and 180."""
    r = np.asarray(rotation, dtype=np.float64)
    axial = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    return math.degrees(math.atan2(0.5 * float(np.linalg.norm(axial)), 0.5 * (float(np.trace(r)) - 1.0)))


def rigid_fit(src: np.ndarray, dst: np.ndarray) -> RigidFit:
    """Kabsch fit of src (k, 3) onto dst (k, 3), k >= 1, proper rotations only."""
    a, b = np.asarray(src, dtype=np.float64), np.asarray(dst, dtype=np.float64)
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    flip = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(vt.T @ u.T)) or 1.0)])
    rotation = vt.T @ flip @ u.T
    translation = cb - rotation @ ca
    residual = a @ rotation.T + translation - b
    return RigidFit(rotation=rotation, translation=translation, rms=float(np.sqrt((residual**2).sum(axis=1).mean())))
