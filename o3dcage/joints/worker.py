"""The PointNet++ regressor in a helper process, loaded while the geometry stages run.

Importing PyTorch and loading the weights cost about 1.3 s of one core, and
the regressor is needed only after the medial axis (stage 5).  The pipeline
therefore starts :class:`ModelWorker` before sampling (:func:`start_model_worker`,
which also decides whether a core is free for it): a second Python
interpreter (``python -m o3dcage.joints.worker``, not a fork, so no thread or
OpenMP state is inherited) imports PyTorch and loads the weights on the other
core while this process samples the surface and shrinks the medial balls.
:meth:`ModelWorker.predict` then sends the balls and receives the joints.

The helper runs exactly :func:`o3dcage.joints.pointnet2.predict_from_model`
with PyTorch's default thread count, as the pipeline's own process would;
the pipeline's tests check that both give the same arrays.  Any failure of the
helper (it cannot start, dies, answers with an error or not within
``timeout_s``) raises :class:`WorkerFailed`; the caller then predicts in its
own process, which raises the usual errors (missing or corrupt weights).

Protocol (pickle frames on the helper's stdin / stdout): the parent sends
``{"weights": str | None}``, the helper answers ``("ready",)`` or
``("error", message)``; the parent sends ``{"centers", "radii", "threshold",
"nms_distance", "seed"}``, the helper answers ``("ok", centers, radii,
scores)`` or ``("error", message)`` and exits.
"""
from __future__ import annotations

import os
import pickle
import select
import subprocess
import sys
from typing import Any, BinaryIO

import numpy as np


class WorkerFailed(RuntimeError):
    """The helper process could not deliver a prediction (the caller falls back)."""


def _send(stream: BinaryIO, message: Any) -> None:
    pickle.dump(message, stream, protocol=pickle.HIGHEST_PROTOCOL)
    stream.flush()


class ModelWorker:
    """A helper process holding the PointNet++ weights ``weights`` (None = shipped).

    Use as a context manager (the helper is stopped on exit) or call
    :meth:`close`.  ``timeout_s`` bounds the wait for each answer.  Never
    raises on start: a helper that cannot start sets :attr:`failure` and
    :meth:`predict` raises :class:`WorkerFailed`.
    """

    def __init__(self, weights: str | None = None, timeout_s: float = 120.0) -> None:
        self.timeout_s = float(timeout_s)
        #: why the helper failed (None while it works)
        self.failure: str | None = None
        self._proc: subprocess.Popen | None = None
        env = dict(os.environ)
        # the helper imports o3dcage from where this process found it
        env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "o3dcage.joints.worker"],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env,
            )
            _send(self._proc.stdin, {"weights": None if weights is None else str(weights)})
        except (OSError, ValueError) as exc:  # predict() raises WorkerFailed with this message
            self._fail(f"the joint model helper did not start: {exc}")

    def _receive(self) -> tuple:
        proc = self._proc
        if proc is None:
            raise self._fail(self.failure or "the joint model helper is closed")
        ready, _, _ = select.select([proc.stdout], [], [], self.timeout_s)
        if not ready:
            raise self._fail(f"the joint model helper gave no answer within {self.timeout_s:g} s")
        try:
            message = pickle.load(proc.stdout)
        except (EOFError, pickle.UnpicklingError, OSError) as exc:
            raise self._fail(f"the joint model helper stopped (exit code {proc.poll()}): {exc!r}") from exc
        if not (isinstance(message, tuple) and message and message[0] in ("ready", "ok")):
            detail = message[1] if isinstance(message, tuple) and len(message) > 1 else repr(message)
            raise self._fail(f"the joint model helper failed: {detail}")
        return message

    def predict(
        self, centers: np.ndarray, radii: np.ndarray, threshold: float | None, nms_distance: float | None, seed: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joints from medial balls (k, 3) float64 / (k,) float64, as
        :func:`~o3dcage.joints.pointnet2.predict_from_model`: ((j, 3) centres,
        (j,) radii, (j,) scores) float64.  Raises :class:`WorkerFailed`."""
        self._receive()  # ("ready",): the weights are loaded
        try:
            _send(self._proc.stdin, {
                "centers": np.asarray(centers, dtype=np.float64), "radii": np.asarray(radii, dtype=np.float64),
                "threshold": threshold, "nms_distance": nms_distance, "seed": int(seed),
            })
        except (OSError, ValueError, AttributeError) as exc:
            raise self._fail(f"the joint model helper did not take the balls: {exc}") from exc
        _, c, r, s = self._receive()
        self.close()
        return np.asarray(c), np.asarray(r), np.asarray(s)

    def _fail(self, message: str) -> WorkerFailed:
        """Stop the helper, remember why, and return the exception to raise."""
        self.failure = message
        self.close()
        return WorkerFailed(message)

    def close(self) -> None:
        """Stop the helper (idempotent)."""
        proc, self._proc = getattr(self, "_proc", None), None
        if proc is None:
            return
        for stream in (proc.stdin, proc.stdout):
            try:
                if stream is not None:
                    stream.close()
            except OSError:
                pass
        try:
            proc.wait(timeout=0.5)  # it exits at once after its answer; mid-import it is killed
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()

    def __enter__(self) -> "ModelWorker":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def start_model_worker(cfg: Any) -> tuple["ModelWorker | None", str | None]:
    """A :class:`ModelWorker` loading the regressor while the geometry stages
    run, and why none was started (None: not asked for); ``cfg``: a JointsConfig.

    Started for ``joints.method=pointnet2`` on POSIX when ``joints.helper`` is true,
    or null (auto) and a core is free; where every core is busy (parallel runs) the
    helper would only compete with them.  A helper that fails hands the regressor
    back to this process."""
    from o3dcage.config import JointsMethod

    if cfg.helper is False or os.name != "posix":
        return None, None
    if getattr(cfg.method, "value", cfg.method) != JointsMethod.pointnet2.value:
        return None, None  # (a bad method name is reported by the joints stage)
    if cfg.helper is None:
        busy = busy_cores()
        if busy is not None:
            return None, busy
    return ModelWorker(cfg.weights), None


def busy_cores() -> str | None:
    """Why no core is free for a helper process (None when one is): fewer than two
    usable cores, or a 1-minute load average at or above the cores less a quarter
    (this run itself counts about one)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    if cores < 2:
        return f"{cores} usable core"
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):
        return None
    if load >= cores - 0.25:
        return f"load average {load:.2f} on {cores} cores"
    return None


def main() -> int:
    """The helper's side of the protocol (module doc)."""
    # the protocol owns the real stdout; anything printed goes to stderr
    out = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    inp = sys.stdin.buffer
    try:
        request = pickle.load(inp)
        from o3dcage.joints.pointnet2 import load_weights, predict_from_model

        model = load_weights(request.get("weights"))
    except Exception as exc:  # reported to the parent, which falls back to its own process
        _send(out, ("error", f"{type(exc).__name__}: {exc}"))
        return 1
    _send(out, ("ready",))
    try:
        job = pickle.load(inp)
    except EOFError:  # the parent needs no prediction after all
        return 0
    try:
        pred = predict_from_model(model, job["centers"], job["radii"], job["threshold"], job["nms_distance"],
                                  job["seed"])
    except Exception as exc:
        _send(out, ("error", f"{type(exc).__name__}: {exc}"))
        return 1
    _send(out, ("ok", pred.centers, pred.radii, pred.scores))
    return 0


if __name__ == "__main__":
    code = main()
    sys.stderr.flush()
    # everything is sent: skip PyTorch's interpreter teardown (~0.5 s the parent would wait for)
    os._exit(code)
