"""The compiled (numba) kernels, loaded before the timed stages.

numba compiles a kernel on its first call and keeps the machine code in its
on-disk cache (``__pycache__`` beside the module, or ``NUMBA_CACHE_DIR``), so
the first run of an install compiles (a few seconds per kernel), every later
process only loads (~0.3 s in all, most of it numba's own start-up).
:func:`load_kernels` calls each kernel module's ``warm_up``, which runs its
kernels once on a tiny input (the slicing one also on read-only faces, as a
Shape holds them: numba compiles each argument type apart), so that this cost
is the pipeline's ``kernels`` stage instead of hiding in whichever stage
happens to call a kernel first.
"""
from __future__ import annotations

import time


def load_kernels() -> float:
    """Compile or load every compiled kernel of the package; returns the seconds it took."""
    from o3dcage.coarse import collapse
    from o3dcage.geometry import box_pairs, cell_grid, intersect, slicing, tridist
    from o3dcage.inflate import decimate, ring_guard

    start = time.perf_counter()
    for module in (intersect, tridist, box_pairs, cell_grid, slicing, decimate, collapse, ring_guard):
        module.warm_up()
    return time.perf_counter() - start
