"""Limits of one run: the memory it may take and the time it may run (``run.*`` of the config).

:func:`check_memory` refuses, before the heavy stages, a run whose estimated peak memory is above
``run.max_memory_gb`` (null: 80 % of the memory this process may use). :func:`deadline` stops the
stage that is running when ``run.timeout_s`` seconds have passed since the run began. It needs the
main thread (Python delivers signals there only); elsewhere, as in a thread pool, the run has no
time limit.
"""
from __future__ import annotations

import os
import signal
import threading
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

from o3dcage.config import RunConfig
from o3dcage.errors import ResourceError, RunTimeoutError

#: memory of the imported libraries and the fixed-size stages (torch, Open3D, numba, 50k samples)
BASE_MEMORY_GB = 1.0
#: peak memory per input face (the mesh, its ray scene, its distance scene and its manifold copy),
#: about twice what runs of 14k to 220k faces took
MEMORY_PER_FACE_GB = 1.5e-6
#: peak memory per surface sample (samples, normals, medial balls, kd-trees)
MEMORY_PER_SAMPLE_GB = 2e-6
#: share of the machine's memory a run may take when ``run.max_memory_gb`` is null
DEFAULT_MEMORY_SHARE = 0.8


def memory_estimate_gb(faces: int, samples: int) -> float:
    """Estimated peak memory (GB) of a run on a mesh of ``faces`` faces with ``samples`` samples."""
    return BASE_MEMORY_GB + MEMORY_PER_FACE_GB * faces + MEMORY_PER_SAMPLE_GB * samples


def machine_memory_gb() -> float:
    """The memory this process may use (GB): the machine's, or its cgroup's limit when lower."""
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 1e9
    limit_file = Path("/sys/fs/cgroup/memory.max")
    try:
        text = limit_file.read_text().strip()
    except OSError:
        return total
    return min(total, int(text) / 1e9) if text.isdigit() else total


def memory_limit_gb(cfg: RunConfig) -> float:
    """``run.max_memory_gb``, or :data:`DEFAULT_MEMORY_SHARE` of :func:`machine_memory_gb`."""
    return cfg.max_memory_gb if cfg.max_memory_gb is not None else DEFAULT_MEMORY_SHARE * machine_memory_gb()


def check_memory(faces: int, samples: int, cfg: RunConfig) -> float:
    """The run's memory estimate (GB); :class:`ResourceError` when it is above the limit."""
    estimate = memory_estimate_gb(faces, samples)
    limit = memory_limit_gb(cfg)
    if estimate > limit:
        raise ResourceError(
            f"a mesh of {faces} faces with {samples} samples needs about {estimate:.1f} GB, "
            f"above run.max_memory_gb={limit:.3g} GB",
            faces=faces, samples=samples, estimate_gb=estimate, limit_gb=limit,
        )
    return estimate


@dataclass(slots=True)
class _Expiry:
    """Set by the alarm: the stage that was running when the time ran out."""

    stage: str | None = None


@contextmanager
def deadline(timeout_s: float | None, current_stage: Callable[[], str]) -> Iterator[None]:
    """Raise :class:`RunTimeoutError` in the main thread ``timeout_s`` seconds from now, naming
    ``current_stage()``; the previous SIGALRM handler and timer are restored on the way out.

    An extension module that turns the alarm's exception into one of its own (pybind11 does
    while a module initialises) still ends the block with :class:`RunTimeoutError`. No limit
    when ``timeout_s`` is None or outside the main thread."""
    if timeout_s is None or threading.current_thread() is not threading.main_thread():
        yield
        return
    expiry = _Expiry()

    def stop(signum: int, frame: object) -> None:
        expiry.stage = current_stage()
        raise RunTimeoutError(expiry.stage, timeout_s)

    previous = signal.signal(signal.SIGALRM, stop)
    outer_timer = signal.setitimer(signal.ITIMER_REAL, timeout_s)
    try:
        yield
    except Exception as error:
        if expiry.stage is not None and not isinstance(error, RunTimeoutError):
            raise RunTimeoutError(expiry.stage, timeout_s) from error
        raise
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
        if outer_timer[0] > 0:  # a caller's own alarm goes on (without the time spent here)
            signal.setitimer(signal.ITIMER_REAL, *outer_timer)
