"""Small 3-vector helpers that numpy's general versions make slow on small arrays."""
from __future__ import annotations

import numpy as np


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of broadcastable (..., 3) float arrays, (..., 3).

    The same arithmetic as ``np.cross`` (a1 b2 - a2 b1, ...: the same floats)
    without its axis handling, which costs more than the product itself on the
    few-triangle arrays of the collapse and intersection tests."""
    a = np.asarray(a)
    b = np.asarray(b)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)
