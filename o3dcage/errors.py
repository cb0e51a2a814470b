"""Exception hierarchy of o3dcage.

Every error carries the measured facts that made it fail, both in its message
(one line, suitable for the CLI) and as a ``facts`` dict (for ``report.json``).
"""
from __future__ import annotations

from typing import Any


class O3dcageError(Exception):
    """Base class of every error o3dcage raises on purpose.

    Parameters
    ----------
    message:
        One line naming what was measured, e.g.
        ``"mesh has 12 boundary edges: not closed"``.
    **facts:
        Measured values behind the message (JSON-serialisable).
    """

    #: value of ``report.json`` ``status`` for this error
    status = "failed"

    def __init__(self, message: str, **facts: Any) -> None:
        super().__init__(message)
        self.message = " ".join(str(message).split())
        self.facts: dict[str, Any] = dict(facts)

    def __str__(self) -> str:
        return self.message

    def to_dict(self) -> dict[str, Any]:
        return {"type": type(self).__name__, "message": self.message, "facts": self.facts}


class InvalidMeshError(O3dcageError):
    """The input mesh cannot be used (unreadable, open, non-manifold, ...)."""

    status = "invalid_input"


class NotClosedError(InvalidMeshError):
    """A usable triangle set that is not one closed 2-manifold (open, non-manifold,
    non-orientable, flat, ...): ``input.mode=auto`` takes it as a soup."""


class ConfigError(O3dcageError):
    """A configuration value is out of range or inconsistent."""

    status = "invalid_input"


class StageError(O3dcageError):
    """A pipeline stage could not produce its output for a valid input."""

    status = "failed"

    def __init__(self, stage: str, message: str, **facts: Any) -> None:
        super().__init__(f"{stage}: {message}", stage=stage, **facts)
        self.stage = stage


class ResourceError(O3dcageError):
    """The run would exceed a resource limit (memory, disk) or cannot write its outputs;
    raised before the heavy stages start."""

    status = "invalid_input"


class RunTimeoutError(O3dcageError):
    """A stage ran past ``run.timeout_s``."""

    status = "failed"

    def __init__(self, stage: str, timeout_s: float, **facts: Any) -> None:
        super().__init__(f"{stage}: stopped after run.timeout_s={timeout_s:g} s", stage=stage,
                         timeout_s=timeout_s, **facts)
        self.stage = stage
