"""Joint prediction stage: ``predict_joints`` dispatches on ``joints.method``.

* ``pointnet2`` — the PointNet++ regressor on the medial balls
  (:mod:`o3dcage.joints.pointnet2`, shipped weights in ``weights/``);
* ``radius`` — the paper's radius-change rule along skeleton branches
  (:mod:`o3dcage.joints.radius`), the baseline;
* ``manual`` — ``joints.points`` in the input's own coordinates
  (:mod:`o3dcage.joints.manual`);
* ``none`` — no joints.

``joints.extra`` (input coordinates) adds manual points to any method.  All
joints are then merged (closer than ``joints.merge_distance``) and put on the
skeleton, splitting its edges (:mod:`o3dcage.joints.snap`): a joint within
``joints.pull_distance`` of the skeleton keeps its position (the split node is
placed at the joint, when the bent edges stay inside the shape up to
``joints.pull_tolerance``), a farther one is projected onto the skeleton.
"""
from __future__ import annotations

import numpy as np

from o3dcage.config import JointsConfig, JointsMethod
from o3dcage.errors import ConfigError
from o3dcage.records import Joints, MedialAxis, Shape, Skeleton
from o3dcage.joints.manual import manual_joints
from o3dcage.joints.radius import radius_joints
from o3dcage.joints.snap import Snapped, shape_inside_test, snap_to_skeleton
from o3dcage.joints.worker import ModelWorker, WorkerFailed

__all__ = ["ModelWorker", "place_joints", "predict_joints", "raw_joints"]


def raw_joints(
    shape: Shape, skeleton: Skeleton, medial: MedialAxis, cfg: JointsConfig, seed: int = 0,
    worker: ModelWorker | None = None,
) -> tuple[np.ndarray, np.ndarray, str]:
    """Joints of ``cfg.method`` (plus ``cfg.extra``) before merging and snapping.

    Returns ((j, 3) float64 unit-space centres, (j,) float64 radii (nan =
    unknown), source string).  Raises ConfigError for a bad method or points,
    StageError / WeightsError from the model.  ``worker``: a
    :class:`~o3dcage.joints.worker.ModelWorker` started on ``cfg.weights``
    runs the regressor (same arrays); when it fails, this process does.
    """
    try:
        method = JointsMethod(getattr(cfg.method, "value", cfg.method))
    except ValueError as exc:
        choices = ", ".join(m.value for m in JointsMethod)
        raise ConfigError(f"joints.method must be one of {choices}, got {cfg.method!r}") from exc
    if method is JointsMethod.none:
        centers, radii = np.zeros((0, 3)), np.zeros(0)
    elif method is JointsMethod.radius:
        centers, radii = radius_joints(skeleton, cfg.radius_change, cfg.radius_window, cfg.radius_end_margin)
    elif method is JointsMethod.manual:
        if not cfg.points:
            raise ConfigError("joints=manual needs joints.points=[[x,y,z],...] (input coordinates)")
        centers, radii = manual_joints(cfg.points, shape.normalization, "joints.points")
    else:
        centers = None
        if worker is not None:
            try:
                centers, radii, _ = worker.predict(medial.centers, medial.radii, cfg.threshold, cfg.nms_distance, seed)
            except WorkerFailed:
                centers = None  # worker.failure says why; the regressor runs here instead
        if centers is None:
            from o3dcage.joints.pointnet2 import predict_pointnet2

            pred = predict_pointnet2(medial, cfg, seed=seed)
            centers, radii = pred.centers, pred.radii
    source = method.value
    if cfg.extra:
        extra_c, extra_r = manual_joints(cfg.extra, shape.normalization, "joints.extra")
        centers = np.vstack([centers, extra_c])
        radii = np.concatenate([radii, extra_r])
        if method is not JointsMethod.manual:
            source += "+manual"
    return centers, radii, source


def predict_joints(
    shape: Shape, skeleton: Skeleton, medial: MedialAxis, cfg: JointsConfig, seed: int = 0,
    worker: ModelWorker | None = None,
) -> tuple[Joints, Skeleton]:
    """Joint spheres of ``shape`` snapped onto ``skeleton``.

    Returns (Joints in unit space, every centre on a node of the returned
    skeleton; the skeleton with edges split at joints).  Deterministic for a
    given input, config and ``seed``; ``worker`` as in :func:`raw_joints`.
    """
    centers, radii, source = raw_joints(shape, skeleton, medial, cfg, seed, worker)
    snapped = place_joints(shape, skeleton, centers, radii, cfg)
    return Joints(centers=snapped.centers, radii=snapped.radii, source=source), snapped.skeleton


def place_joints(shape: Shape, skeleton: Skeleton, centers: np.ndarray, radii: np.ndarray, cfg: JointsConfig) -> Snapped:
    """Merge raw joints ((j, 3) unit-space centres, (j,) radii, nan = unknown) and put them on
    ``skeleton`` with ``cfg.merge_distance`` / ``cfg.pull_distance`` / ``cfg.pull_tolerance``
    (:func:`~o3dcage.joints.snap.snap_to_skeleton`, pulled edges tested against ``shape``)."""
    for name in ("merge_distance", "pull_distance", "pull_tolerance"):
        if getattr(cfg, name) < 0:
            raise ConfigError(f"joints.{name} must be >= 0, got {getattr(cfg, name)}")
    inside = shape_inside_test(shape, cfg.pull_tolerance) if cfg.pull_distance > 0 and len(centers) else None
    return snap_to_skeleton(skeleton, centers, radii, cfg.merge_distance, cfg.pull_distance, inside)
