"""Training of the PointNet++ joint regressor (used by ``scripts/train_joints.py``).

Reproducible from ``seed``: example generation is deterministic per
(family, shape seed); the resampling variants, the epoch orders and the
rotation augmentation come from ``numpy`` generators seeded with ``seed``;
the network initialisation from ``torch.manual_seed(seed)``; training stops
after a fixed number of epochs (never on wall-clock time).  The loss is
documented in :mod:`o3dcage.joints.pointnet2`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Sequence

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from o3dcage.joints.train.data import Example
from o3dcage.joints.metrics import match_joints, summarize
from o3dcage.joints.pointnet2 import (
    FLIPS,
    JointNet,
    LossConfig,
    ModelConfig,
    feature_channels,
    forward_averaged,
    fps_levels,
    network_inputs,
    nms,
    resample_many,
)


@dataclass
class OptimConfig:
    epochs: int = 26
    batch_size: int = 8
    lr: float = 2e-3
    weight_decay: float = 1e-5
    #: resampled variants per training shape (different FPS starts)
    variants: int = 2
    #: rotation augmentation of every training batch element (uniform when the model
    #: is not canonical; else an axis-pair flip and a small rotation)
    rotate: bool = True
    flips: bool = True
    augment_deg: float = 20.0


@dataclass
class Prepared:
    """Fixed-size tensors of a list of examples (V variants each).

    xyz (n, V, N, 3) in the network frame, radii (n, V, N), features (n, V, N, F) or None,
    fps: 3 tensors (n, V, S_l);
    joints / joint_radii / surf_nb: per-example lists; surface (n, s, 3).
    """

    names: list[str]
    families: list[str]
    xyz: torch.Tensor
    radii: torch.Tensor
    features: torch.Tensor | None
    #: (n, V, 3, 3) float64: network frame = input frame @ R
    rotations: np.ndarray
    fps: list[torch.Tensor]
    surface: torch.Tensor
    joints: list[np.ndarray]
    joint_radii: list[np.ndarray]
    surf_nb: list[np.ndarray]


def prepare(examples: Sequence[Example], model: ModelConfig, loss: LossConfig, variants: int, seed: int) -> Prepared:
    """Resample every example ``variants`` times (seeded) and precompute FPS levels."""
    n = len(examples)
    s = max(len(e.surface) for e in examples)
    surface = np.zeros((n, s, 3), np.float32)
    nbs = []
    seeds = [seed * 100003 + ex.seed * 17 + v for ex in examples for v in range(variants)]
    xyz, rad = resample_many(
        [ex.medial_centers for ex in examples for _ in range(variants)],
        [ex.medial_radii for ex in examples for _ in range(variants)],
        model.points, model.pool, seeds,
    )
    rots = np.zeros((n * variants, 3, 3))
    nfeat = feature_channels(model)
    feats = np.zeros((n * variants, model.points, nfeat), np.float32)
    for k in range(n * variants):
        pts, f, rots[k] = network_inputs(xyz[k], rad[k], model)
        xyz[k] = pts
        if f is not None:
            feats[k] = f
    xyz = xyz.reshape(n, variants, model.points, 3)
    rad = rad.reshape(n, variants, model.points)
    for i, ex in enumerate(examples):
        surf = ex.surface
        # pad by repeating: duplicates change neither nearest distances nor neighbour sets
        surface[i] = surf[np.arange(s) % len(surf)]
        if len(ex.joints):
            k = min(loss.surface_neighbors, len(surf))
            _, nb = cKDTree(surf).query(ex.joints, k=k)
            nbs.append(np.asarray(nb, dtype=np.int64).reshape(len(ex.joints), k))
        else:
            nbs.append(np.zeros((0, loss.surface_neighbors), np.int64))
    xyz_t = torch.from_numpy(xyz)
    flat = xyz_t.reshape(n * variants, model.points, 3)
    levels = [[] for _ in model.sa_npoint]
    for start in range(0, len(flat), 64):
        for lvl, idx in enumerate(fps_levels(flat[start : start + 64], model)):
            levels[lvl].append(idx)
    fps = [torch.cat(chunks).reshape(n, variants, -1) for chunks in levels]
    return Prepared(
        names=[e.name for e in examples],
        families=[e.family for e in examples],
        xyz=xyz_t,
        radii=torch.from_numpy(rad),
        features=torch.from_numpy(feats.reshape(n, variants, model.points, nfeat)) if nfeat else None,
        rotations=rots.reshape(n, variants, 3, 3),
        fps=fps,
        surface=torch.from_numpy(surface),
        joints=[np.asarray(e.joints, np.float64) for e in examples],
        joint_radii=[np.asarray(e.joint_radii, np.float64) for e in examples],
        surf_nb=nbs,
    )


def random_rotations(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 3, 3) float64 uniformly random rotations (normalised Gaussian quaternions)."""
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


def small_rotations(rng: np.random.Generator, n: int, max_deg: float) -> np.ndarray:
    """(n, 3, 3) rotations about uniformly random axes by angles uniform in [0, max_deg]."""
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    ang = np.deg2rad(rng.uniform(0.0, max_deg, size=n))
    k = np.zeros((n, 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    k = k - k.transpose(0, 2, 1)
    s, c = np.sin(ang)[:, None, None], np.cos(ang)[:, None, None]
    return np.eye(3)[None] + s * k + (1 - c) * (k @ k)


def augment_rotations(
    rng: np.random.Generator, n: int, canonical: bool, optim: "OptimConfig"
) -> np.ndarray | None:
    """Training rotations of a batch: in the canonical frame a random axis-pair flip
    times a small rotation (up to ``optim.augment_deg``); otherwise uniformly random."""
    if not optim.rotate:
        return None
    if not canonical:
        return random_rotations(rng, n)
    flips = FLIPS[rng.integers(len(FLIPS), size=n)] if optim.flips else np.repeat(np.eye(3)[None], n, 0)
    return flips @ small_rotations(rng, n, optim.augment_deg)


def match(
    centers: np.ndarray, radii: np.ndarray, joints: np.ndarray, joint_radii: np.ndarray, cfg: LossConfig
) -> tuple[np.ndarray, np.ndarray]:
    """One-to-many Hungarian matching of candidates to ground-truth joints.

    centers (S, 3), radii (S,), joints (J, 3), joint_radii (J,) ->
    ((m,) candidate indices, (m,) joint indices) of the kept pairs (see the loss).
    """
    if len(joints) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    d = np.linalg.norm(centers[:, None, :] - joints[None, :, :], axis=-1)
    cost = d + np.abs(radii[:, None] - joint_radii[None, :])
    reps = max(1, min(cfg.replicas, len(centers) // len(joints)))
    rows, cols = linear_sum_assignment(np.tile(cost, (1, reps)))
    cols = cols % len(joints)
    ok = d[rows, cols] <= cfg.gate
    return rows[ok].astype(np.int64), cols[ok].astype(np.int64)


def batch_loss(
    seeds: torch.Tensor,
    out_centers: torch.Tensor,
    out_radii: torch.Tensor,
    out_logits: torch.Tensor,
    surface: torch.Tensor,
    joints: list[np.ndarray],
    joint_radii: list[np.ndarray],
    surf_nb: list[np.ndarray],
    cfg: LossConfig,
) -> tuple[torch.Tensor, dict[str, float]]:
    """The loss of :mod:`o3dcage.joints.pointnet2` averaged over the batch.

    seeds (B, S, 3) candidate seeds; out_* (B, S[, 3]); surface (B, s, 3) (already in the batch's rotated frame);
    joints[b] (J_b, 3) in the same frame.
    """
    b = out_centers.shape[0]
    target = torch.zeros_like(out_logits)
    if cfg.exist_sigma > 0:
        # existence target: a Gaussian of the candidate seed's distance to the nearest joint
        for i in range(b):
            if len(joints[i]):
                g = torch.from_numpy(joints[i]).to(seeds.dtype)
                d2 = torch.cdist(seeds[i], g).min(dim=1).values ** 2
                target[i] = torch.exp(-d2 / (2.0 * cfg.exist_sigma**2))
    l_joint = out_centers.new_zeros(())
    l_sp = out_centers.new_zeros(())
    n_shapes_matched = 0
    c_np = out_centers.detach().double().numpy()
    r_np = out_radii.detach().double().numpy()
    for i in range(b):
        rows, cols = match(c_np[i], r_np[i], joints[i], joint_radii[i], cfg)
        if len(rows) == 0:
            continue
        n_shapes_matched += 1
        rows_t = torch.from_numpy(rows)
        if cfg.exist_sigma <= 0:
            target[i, rows_t] = 1.0
        c = out_centers[i, rows_t]
        r = out_radii[i, rows_t]
        g = torch.from_numpy(joints[i][cols]).to(c.dtype)
        q = torch.from_numpy(joint_radii[i][cols]).to(c.dtype)
        l_joint = l_joint + ((c - g).abs().sum(-1) + (r - q).abs()).mean()
        # Eq. 1 on the matched spheres
        nb = surface[i][torch.from_numpy(surf_nb[i][cols])]  # (m, n_y, 3)
        first = ((nb - c[:, None, :]).norm(dim=-1) - r[:, None]).abs().mean(-1)
        nearest = torch.cdist(c[None], surface[i][None])[0].min(dim=-1).values
        second = (nearest - r).abs()
        l_sp = l_sp + (first + second).mean()
    l_exist = torch.nn.functional.binary_cross_entropy_with_logits(out_logits, target)
    denom = max(b, 1)
    l_joint = l_joint / denom
    l_sp = l_sp / denom
    total = cfg.w_joint * l_joint + cfg.w_exist * l_exist + cfg.w_sp * l_sp
    return total, {
        "loss": float(total.detach()),
        "joint": float(l_joint.detach()),
        "exist": float(l_exist.detach()),
        "sp": float(l_sp.detach()),
        "positives": float(target.sum()) / denom,
    }


def train(
    data: Prepared,
    model_cfg: ModelConfig,
    loss_cfg: LossConfig,
    optim: OptimConfig,
    seed: int,
    log: Callable[[str], None] = print,
) -> tuple[JointNet, list[dict[str, Any]]]:
    """Train a fresh network on ``data``; returns it (eval mode) and the per-epoch history."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x5EED]))
    net = JointNet(model_cfg)
    opt = torch.optim.Adam(net.parameters(), lr=optim.lr, weight_decay=optim.weight_decay)
    n = data.xyz.shape[0]
    steps_per_epoch = (n + optim.batch_size - 1) // optim.batch_size
    total_steps = max(1, optim.epochs * steps_per_epoch)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=optim.lr, total_steps=total_steps, pct_start=0.1)
    history = []
    for epoch in range(optim.epochs):
        net.train()
        order = rng.permutation(n)
        t0 = time.perf_counter()
        sums: dict[str, float] = {}
        for step in range(steps_per_epoch):
            sel = order[step * optim.batch_size : (step + 1) * optim.batch_size]
            if len(sel) < 2:  # BatchNorm needs two shapes
                continue
            var = rng.integers(data.xyz.shape[1], size=len(sel))
            sel_t, var_t = torch.from_numpy(sel), torch.from_numpy(var)
            xyz = data.xyz[sel_t, var_t]
            radii = data.radii[sel_t, var_t]
            fps = [f[sel_t, var_t] for f in data.fps]
            feats = None if data.features is None else data.features[sel_t, var_t]
            frame = data.rotations[sel, var]  # (b, 3, 3): network = input @ R
            frame_t = torch.from_numpy(frame).float()
            surface = data.surface[sel_t] @ frame_t
            joints = [data.joints[k] @ f for k, f in zip(sel, frame)]
            rot = augment_rotations(rng, len(sel), model_cfg.canonical, optim)
            if rot is not None:
                rot_t = torch.from_numpy(rot).float()
                xyz = xyz @ rot_t.transpose(1, 2)
                surface = surface @ rot_t.transpose(1, 2)
                joints = [j @ r.T for j, r in zip(joints, rot)]
            out = net(xyz, radii, fps, feats)
            loss, parts = batch_loss(
                out.seeds, out.centers, out.radii, out.logits, surface, joints,
                [data.joint_radii[k] for k in sel], [data.surf_nb[k] for k in sel], loss_cfg,
            )
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            for k, v in parts.items():
                sums[k] = sums.get(k, 0.0) + v
        means = {k: v / steps_per_epoch for k, v in sums.items()}
        means.update(epoch=epoch + 1, seconds=time.perf_counter() - t0)
        history.append(means)
        log(
            f"epoch {epoch + 1}/{optim.epochs}: loss {means.get('loss', 0):.4f} joint {means.get('joint', 0):.4f} "
            f"exist {means.get('exist', 0):.4f} sp {means.get('sp', 0):.4f} ({means['seconds']:.0f} s)"
        )
    net.eval()
    return net, history


@torch.no_grad()
def candidate_outputs(
    net: JointNet, data: Prepared, batch: int = 16, flips: bool = False, variant: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All candidates of one variant of every example, centres in the input frame:
    (n, S, 3), (n, S), (n, S) scores (optionally averaged over the 4 axis-pair flips)."""
    net.eval()
    v = variant
    cs, rs, ss = [], [], []
    for s in range(0, data.xyz.shape[0], batch):
        sl = slice(s, s + batch)
        feats = None if data.features is None else data.features[sl, v]
        c, r, sc = forward_averaged(net, data.xyz[sl, v], data.radii[sl, v], [f[sl, v] for f in data.fps], feats, flips)
        # back to the input frame: input = network @ R^T
        cs.append(np.einsum("bsj,bij->bsi", c, data.rotations[sl, v]))
        rs.append(r)
        ss.append(sc)
    return np.concatenate(cs), np.concatenate(rs), np.concatenate(ss)


def evaluate_candidates(
    centers: np.ndarray,
    scores: np.ndarray,
    truth: list[np.ndarray],
    families: list[str],
    threshold: float,
    nms_distance: float,
    tolerance: float = 0.05,
) -> dict[str, Any]:
    """F1 etc. overall and per family after threshold + NMS."""
    counts = []
    radii = np.zeros(scores.shape)
    for c, r, s, t in zip(centers, radii, scores, truth):
        jc, _, _ = nms(c, r, s, threshold, nms_distance)
        counts.append(match_joints(jc, t, tolerance))
    result: dict[str, Any] = {"all": summarize(counts)}
    for fam in sorted(set(families)):
        result[fam] = summarize([c for c, f in zip(counts, families) if f == fam])
    return result


def choose_threshold(
    centers: np.ndarray, scores: np.ndarray, truth: list[np.ndarray], families: list[str],
    nms_distance: float, grid: Sequence[float] = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7),
) -> tuple[float, dict[float, float]]:
    """The grid threshold with the best overall F1 (ties: the lower); {threshold: F1}."""
    f1 = {float(t): evaluate_candidates(centers, scores, truth, families, t, nms_distance)["all"]["f1"] for t in grid}
    best = max(f1, key=lambda t: (f1[t], -t))
    return best, f1


def select_inference(
    net: JointNet, val: Prepared, select: "SelectConfig", canonical: bool
) -> tuple[dict[str, Any], dict[str, Any], dict[str, float]]:
    """Choose flips / resamples / threshold / NMS distance by validation F1@0.05.

    ``val`` must hold at least ``max(select.resamples)`` variants; an ensemble of
    k resamplings pools the candidates of variants 0..k-1.  Returns (inference
    dict, validation metrics of the choice, {setting: F1}).  Ties keep the
    earlier (cheaper) setting.
    """
    grid: dict[str, float] = {}
    best: tuple[float, dict[str, Any]] = (-1.0, {})
    chosen: tuple[np.ndarray, np.ndarray] | None = None
    for flips in ([False, True] if canonical else [False]):
        per_variant = [candidate_outputs(net, val, flips=flips, variant=v) for v in range(max(select.resamples))]
        for k in select.resamples:
            c = np.concatenate([per_variant[v][0] for v in range(k)], axis=1)
            s = np.concatenate([per_variant[v][2] for v in range(k)], axis=1)
            for dist in select.nms_distances:
                for thr in select.thresholds:
                    f1 = evaluate_candidates(c, s, val.joints, val.families, thr, dist)["all"]["f1"]
                    grid[f"t{thr:g}_nms{dist:g}_x{k}{'_flips' if flips else ''}"] = f1
                    if f1 > best[0] + 1e-12:
                        best = (f1, {"threshold": float(thr), "nms_distance": float(dist), "flips": flips, "resamples": k})
                        chosen = (c, s)
    inference = best[1]
    assert chosen is not None
    validation = evaluate_candidates(
        chosen[0], chosen[1], val.joints, val.families, inference["threshold"], inference["nms_distance"]
    )
    return inference, validation, grid


@dataclass
class TrainResult:
    net: JointNet
    history: list[dict[str, Any]]
    threshold: float
    threshold_f1: dict[float, float]
    validation: dict[str, Any]
    extra: dict[str, Any] = field(default_factory=dict)


# ----------------------------------------------------------------------------- the training job
@dataclass
class ExampleConfig:
    """How training / evaluation examples are generated (see :class:`~o3dcage.joints.train.data.ExampleSpec`)."""

    points: int = 10000
    oversample: int = 2
    keep: int = 4096
    surface: int = 2048


@dataclass
class SelectConfig:
    """Grids searched on the validation shapes for the inference defaults."""

    thresholds: list[float] = field(default_factory=lambda: [0.3, 0.35, 0.4, 0.45, 0.5, 0.6])
    #: ensembles of this many resamplings are tried (each also with the 4 flips averaged)
    resamples: list[int] = field(default_factory=lambda: [1, 3])
    nms_distances: list[float] = field(default_factory=lambda: [0.06, 0.08, 0.1, 0.12])


@dataclass
class TrainJointsConfig:
    """Config of ``scripts/train_joints.py`` (YAML: ``conf/train_joints.yaml``)."""

    seed: int = 0
    #: example cache (never inside the repository); examples go to ``<cache>/train``
    cache: str = "/tmp/o3dcage_joints"
    families: list[str] = field(
        default_factory=lambda: ["humanoid", "hand", "quadruped", "octopus", "chair", "table", "airplane"]
    )
    #: shape seeds [start, stop) per family for training and for validation (threshold choice)
    train_seeds: list[int] = field(default_factory=lambda: [0, 270])
    val_seeds: list[int] = field(default_factory=lambda: [270, 300])
    #: generate missing examples first (worker processes)
    generate: bool = True
    workers: int = 1
    #: torch intra-op threads (the machine is shared)
    threads: int = 1
    #: weights output; null = the shipped location o3dcage/joints/weights/joints_pointnet2.pt
    out: Optional[str] = None
    example: ExampleConfig = field(default_factory=ExampleConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    loss: LossConfig = field(default_factory=LossConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)
    select: SelectConfig = field(default_factory=SelectConfig)


def register_train_config() -> None:
    """Store :class:`TrainJointsConfig` as ``base_train_joints`` in Hydra's ConfigStore."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="base_train_joints", node=TrainJointsConfig)


def example_spec(cfg: ExampleConfig) -> Any:
    from o3dcage.joints.train.data import ExampleSpec

    return ExampleSpec(points=cfg.points, oversample=cfg.oversample, keep=cfg.keep, surface=cfg.surface)


def _training_examples(cfg: TrainJointsConfig, log: Callable[[str], None]) -> tuple[list, list, str]:
    """Generate (when ``cfg.generate``) and load the training and validation examples.

    Returns (training examples, validation examples, the digest of the generator that made
    them); refuses overlapping seed ranges, empty sets and examples of another generator."""
    from pathlib import Path

    from o3dcage.joints.train.data import build_examples, cached_generator, generator_digest, load_examples

    cache = Path(cfg.cache) / "train"
    spec = example_spec(cfg.example)
    train_range = range(*cfg.train_seeds)
    val_range = range(*cfg.val_seeds)
    if set(train_range) & set(val_range):
        raise ValueError(f"train_seeds {cfg.train_seeds} and val_seeds {cfg.val_seeds} overlap")
    if cfg.generate:
        status = build_examples(cfg.families, list(train_range) + list(val_range), cache, spec, cfg.workers)
        skipped = sorted(k for k, v in status.items() if v.startswith("skipped"))
        if skipped:
            log(f"skipped {len(skipped)} shapes the generator could not make: {skipped[:5]}...")
    train_ex = load_examples(cache, cfg.families, train_range)
    val_ex = load_examples(cache, cfg.families, val_range)
    if not train_ex or not val_ex:
        raise ValueError(f"no examples in {cache} for the seed ranges (run with generate=true)")
    log(f"{len(train_ex)} training and {len(val_ex)} validation shapes from {cache}")
    digest = generator_digest()
    stale = [ex.name for ex in train_ex + val_ex if cached_generator(cache / f"{ex.name}.npz") != digest]
    if stale:
        raise ValueError(
            f"{len(stale)} examples in {cache} were made by another data_synth version "
            f"(e.g. {stale[:3]}); run with generate=true to rebuild them"
        )
    return train_ex, val_ex, digest


def run_training(cfg: TrainJointsConfig, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Generate/load examples, train, choose threshold + NMS distance on validation, write weights + card.

    Returns the card (also written as JSON next to the weights).
    """
    import datetime
    import json
    from dataclasses import asdict
    from pathlib import Path

    from o3dcage.joints.pointnet2 import DEFAULT_WEIGHTS, save_weights, sha256

    torch.set_num_threads(max(1, int(cfg.threads)))
    t_start = time.perf_counter()
    train_ex, val_ex, digest = _training_examples(cfg, log)
    t_data = time.perf_counter()
    train_data = prepare(train_ex, cfg.model, cfg.loss, cfg.optim.variants, cfg.seed)
    val_data = prepare(val_ex, cfg.model, cfg.loss, max(cfg.select.resamples), cfg.seed + 1)
    t_prep = time.perf_counter()
    net, history = train(train_data, cfg.model, cfg.loss, cfg.optim, cfg.seed, log)
    t_train = time.perf_counter()
    inference, validation, grid = select_inference(net, val_data, cfg.select, cfg.model.canonical)
    log(f"validation F1@0.05 {validation['all']['f1']:.3f} with {inference}")
    out = Path(cfg.out) if cfg.out else DEFAULT_WEIGHTS
    save_weights(net, out, inference)
    card = {
        "file": out.name,
        "sha256": sha256(out),
        "bytes": out.stat().st_size,
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "seed": cfg.seed,
        "data": {
            "generator": "data_synth.families.make_shape(family, seed)",
            "generator_digest": digest,
            "families": list(cfg.families),
            "train_seeds": list(cfg.train_seeds),
            "val_seeds": list(cfg.val_seeds),
            "train_shapes": len(train_ex),
            "val_shapes": len(val_ex),
            "example": asdict(cfg.example),
        },
        "model": asdict(cfg.model),
        "parameters": int(sum(p.numel() for p in net.parameters())),
        "loss": asdict(cfg.loss),
        "optim": asdict(cfg.optim),
        "inference": inference,
        "selection_grid_f1": grid,
        "validation": validation,
        "history": history,
        "seconds": {
            "data": round(t_data - t_start, 1),
            "prepare": round(t_prep - t_data, 1),
            "train": round(t_train - t_prep, 1),
        },
        "torch": torch.__version__,
        "threads": int(cfg.threads),
    }
    card_path = out.with_suffix(".json")
    tmp = card_path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(card, indent=2) + "\n")
    tmp.replace(card_path)
    log(f"wrote {out} ({card['bytes'] / 1e6:.2f} MB) and {card_path}")
    return card
