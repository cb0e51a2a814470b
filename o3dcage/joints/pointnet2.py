r"""PointNet++ joint regressor on medial balls (pure PyTorch, CPU).

Input
    The shape's medial balls, resampled deterministically to a fixed count
    ``N`` (:func:`resample_medial`): centres ``p_i`` (N, 3) and radii ``r_i`` (N,),
    unit-sphere space, rotated into their principal-axis frame
    (:func:`canonical_rotation`; predictions are rotated back), with three
    rotation-invariant local features per ball (:func:`local_features`).

Encoder (PointNet++, Qi et al. 2017, single-scale grouping)
    Three set-abstraction levels — farthest point sampling (:func:`farthest_point_sample`),
    ball query (:func:`ball_query`: the ``K`` nearest points within the radius,
    padded with the nearest), grouping with centroid-relative coordinates,
    shared MLP and max-pool — then two feature-propagation levels
    (inverse-distance interpolation from the 3 nearest coarse points) back to
    the ``S`` level-1 centroids, each concatenated with the global feature.

Head (Point2Skeleton-style convex combinations)
    Every level-1 centroid ``s_j`` is a joint *candidate*.  Its ``K`` ball-query
    neighbours ``p_{jk}`` among the input balls get logits from an MLP of
    ``[(p_{jk} - s_j) / rho, r_{jk}, f_j]``; ``w_{jk} = softmax_k`` (padding
    masked), and the candidate sphere is the convex combination

        c_j = sum_k w_jk p_jk,      rho_j = sum_k w_jk r_jk.

    A second MLP of ``f_j`` gives the existence logit ``e_j``; the score is
    ``sigmoid(e_j)``.  Inference (:func:`run_model`) may average each
    candidate over the 4 axis-pair flips of the principal frame and pool the
    candidates of several resamplings of the balls; it keeps candidates with
    score >= ``threshold`` and merges each group within ``nms_distance`` of a
    higher-scoring one into one joint (score-weighted :func:`nms`).

Loss (per shape; the batch loss is the mean over shapes)
    Let ``g_1..g_J`` be the ground-truth joints with radii ``q_1..q_J`` and
    ``Y`` the surface samples.  **Matching**: the cost
    ``C_jm = ||c_j - g_m||_2 + |rho_j - q_m|`` (no gradient) is solved with
    ``scipy.optimize.linear_sum_assignment`` against every ground-truth joint
    replicated ``k`` times (one-to-many Hungarian matching, each candidate used
    at most once); pairs with ``||c_j - g_m|| > gate`` are dropped.  ``M`` is the
    set of matched pairs ``(j, m)``.

    * joint term        ``L_joint = 1/|M| sum_(j,m) ( ||c_j - g_m||_1 + |rho_j - q_m| )``
    * existence term    ``L_exist = 1/S sum_j BCE(e_j, t_j)`` with the soft target
      ``t_j = exp(-min_m ||s_j - g_m||^2 / (2 sigma^2))`` of the candidate's seed
      ``s_j`` (``sigma = exist_sigma``; with ``exist_sigma = 0``, ``t_j = [j matched]``)
    * sphere-point term (Eq. 1 of the paper on the matched spheres; ``Y_m`` are
      the ``n_y`` samples of ``Y`` nearest to ``g_m``, i.e. the surface points whose
      closest joint sphere is the one of ``g_m``)

          L_sp = 1/|M| sum_(j,m) [ 1/n_y sum_{y in Y_m} | ||y - c_j||_2 - rho_j |
                                   + | min_{y in Y} ||c_j - y||_2 - rho_j | ]

      — the first part asks the points to lie on their closest sphere, the
      second asks each sphere to touch its closest surface point;

    ``L = w_joint L_joint + w_exist L_exist + w_sp L_sp`` (terms over an empty ``M``
    are 0).  The weights and ``k``, ``gate``, ``n_y`` are in
    :class:`LossConfig` and recorded in the weights' card.

Weights
    ``weights/joints_pointnet2.pt`` holds ``{"format", "model", "inference",
    "state_dict"}`` (``torch.load(weights_only=True)``), beside a JSON card.
    A missing or unreadable file raises :class:`~o3dcage.errors.StageError`
    naming it.
"""
from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import torch
from torch import nn

from o3dcage.errors import StageError
from o3dcage.records import MedialAxis

#: weights file format version
WEIGHTS_FORMAT = 1
WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"
DEFAULT_WEIGHTS = WEIGHTS_DIR / "joints_pointnet2.pt"


# ----------------------------------------------------------------------------- configuration
@dataclass
class ModelConfig:
    """Architecture hyper-parameters (stored in the weights file)."""

    #: input medial balls per shape (see :func:`resample_medial`)
    points: int = 1024
    #: medial balls kept (seeded random subset) before farthest point sampling
    pool: int = 4096
    sa_npoint: list[int] = field(default_factory=lambda: [256, 64, 16])
    sa_radius: list[float] = field(default_factory=lambda: [0.1, 0.25, 0.5])
    sa_nsample: list[int] = field(default_factory=lambda: [16, 16, 16])
    sa_mlp: list[list[int]] = field(default_factory=lambda: [[32, 32, 64], [64, 64, 128], [128, 128, 256]])
    fp_mlp: list[list[int]] = field(default_factory=lambda: [[128, 128], [128, 128]])
    #: head: neighbourhood radius and size of each candidate's convex combination
    head_radius: float = 0.1
    head_nsample: int = 16
    head_mlp: list[int] = field(default_factory=lambda: [64, 32])
    #: rotate the input into its principal-axis frame (:func:`canonical_rotation`)
    canonical: bool = True
    #: neighbours of the rotation-invariant local features (:func:`local_features`); 0 = none
    local_features: int = 16
    #: local features at this many scales: k, 2k, 4k, ... neighbours
    feature_scales: int = 1


@dataclass
class LossConfig:
    w_joint: float = 10.0
    w_exist: float = 1.0
    w_sp: float = 2.0
    #: each ground-truth joint is matched to up to this many candidates
    replicas: int = 3
    #: matched pairs farther apart than this (unit space) are dropped
    gate: float = 0.06
    #: surface samples per ground-truth joint in the first sphere-point term
    surface_neighbors: int = 8
    #: existence target: exp(-d^2 / 2 sigma^2) of the seed's distance d to the nearest
    #: joint when > 0; 0 = 1 for matched candidates, 0 otherwise
    exist_sigma: float = 0.0


# ----------------------------------------------------------------------------- PointNet++ ops
def square_distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(B, n, 3), (B, m, 3) -> (B, n, m) squared distances (clamped at 0)."""
    d = (a * a).sum(-1, keepdim=True) - 2.0 * a @ b.transpose(1, 2) + (b * b).sum(-1).unsqueeze(1)
    return d.clamp_min_(0.0)


def farthest_point_sample(xyz: torch.Tensor, npoint: int, start: torch.Tensor | None = None) -> torch.Tensor:
    """(B, N, 3) -> (B, npoint) int64 indices, starting at ``start`` (B,) (default index 0)."""
    b, n, _ = xyz.shape
    npoint = min(npoint, n)
    idx = torch.zeros(b, npoint, dtype=torch.long)
    dist = torch.full((b, n), float("inf"), dtype=xyz.dtype)
    far = torch.zeros(b, dtype=torch.long) if start is None else start.to(torch.long).clone()
    rows = torch.arange(b)
    for i in range(npoint):  # sequential by definition; each step is vectorised over the batch
        idx[:, i] = far
        centre = xyz[rows, far].unsqueeze(1)
        dist = torch.minimum(dist, ((xyz - centre) ** 2).sum(-1))
        far = torch.argmax(dist, dim=1)
    return idx


def ball_query(radius: float, nsample: int, xyz: torch.Tensor, centres: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The ``nsample`` nearest points of ``xyz`` within ``radius`` of each centre.

    xyz: (B, N, 3); centres: (B, S, 3) -> ((B, S, nsample) int64 indices, padded
    with the nearest point; (B, S, nsample) bool, True where the slot is a real
    in-radius neighbour).  The nearest point always counts as real.
    """
    k = min(nsample, xyz.shape[1])
    d = square_distance(centres, xyz)
    dist, idx = torch.topk(d, k, dim=-1, largest=False, sorted=True)
    valid = dist <= radius * radius
    valid[..., 0] = True
    idx = torch.where(valid, idx, idx[..., :1].expand_as(idx))
    return idx, valid


def gather(points: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """points (B, N, C), idx (B, ...) int64 -> (B, ..., C)."""
    b = points.shape[0]
    flat = idx.reshape(b, -1)
    out = torch.gather(points, 1, flat.unsqueeze(-1).expand(-1, -1, points.shape[-1]))
    return out.reshape(*idx.shape, points.shape[-1])


class SharedMLP(nn.Module):
    """Linear + BatchNorm + ReLU layers applied to the last dimension of any tensor."""

    def __init__(self, channels: list[int], last_relu: bool = True) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        for i in range(len(channels) - 1):
            layers.append(nn.Linear(channels[i], channels[i + 1], bias=False))
            layers.append(nn.BatchNorm1d(channels[i + 1]))
            if last_relu or i < len(channels) - 2:
                layers.append(nn.ReLU(inplace=True))
        self.layers = nn.ModuleList(layers)
        self.out_channels = channels[-1]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        shape = x.shape
        y = x.reshape(-1, shape[-1])
        for layer in self.layers:
            y = layer(y)
        return y.reshape(*shape[:-1], y.shape[-1])


class SetAbstraction(nn.Module):
    """FPS -> ball query -> group (relative xyz + features) -> shared MLP -> max-pool."""

    def __init__(self, npoint: int, radius: float, nsample: int, in_channels: int, mlp: list[int]) -> None:
        super().__init__()
        self.npoint, self.radius, self.nsample = npoint, radius, nsample
        self.mlp = SharedMLP([in_channels + 3] + mlp)

    def forward(
        self, xyz: torch.Tensor, feats: torch.Tensor, fps: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(B, N, 3), (B, N, C) [, (B, S) precomputed FPS indices] ->
        centres (B, S, 3), features (B, S, C'), FPS indices (B, S)."""
        if fps is None:
            fps = farthest_point_sample(xyz, self.npoint)
        centres = gather(xyz, fps)
        idx, _ = ball_query(self.radius, self.nsample, xyz, centres)
        rel = (gather(xyz, idx) - centres.unsqueeze(2)) / self.radius
        grouped = torch.cat([rel, gather(feats, idx)], dim=-1)
        return centres, self.mlp(grouped).max(dim=2).values, fps


class FeaturePropagation(nn.Module):
    """Interpolate coarse features to fine points (3-NN inverse distance), concat skip, MLP."""

    def __init__(self, in_channels: int, mlp: list[int]) -> None:
        super().__init__()
        self.mlp = SharedMLP([in_channels] + mlp)

    def forward(
        self, fine_xyz: torch.Tensor, coarse_xyz: torch.Tensor, fine_feats: torch.Tensor, coarse_feats: torch.Tensor
    ) -> torch.Tensor:
        d = square_distance(fine_xyz, coarse_xyz)
        k = min(3, coarse_xyz.shape[1])
        dist, idx = torch.topk(d, k, dim=-1, largest=False)
        w = 1.0 / (dist + 1e-8)
        w = w / w.sum(-1, keepdim=True)
        interp = (gather(coarse_feats, idx) * w.unsqueeze(-1)).sum(2)
        return self.mlp(torch.cat([fine_feats, interp], dim=-1))


@dataclass
class Output:
    """Network output for a batch: candidate spheres and existence logits.

    centers (B, S, 3), radii (B, S), logits (B, S), seeds (B, S, 3).
    """

    centers: torch.Tensor
    radii: torch.Tensor
    logits: torch.Tensor
    seeds: torch.Tensor


class JointNet(nn.Module):
    """PointNet++ encoder + convex-combination joint head (see the module docstring)."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.cfg = cfg
        sa = []
        channels = 1 + feature_channels(cfg)  # radius (+ local features)
        for npoint, radius, nsample, mlp in zip(cfg.sa_npoint, cfg.sa_radius, cfg.sa_nsample, cfg.sa_mlp):
            sa.append(SetAbstraction(npoint, radius, nsample, channels, mlp))
            channels = mlp[-1]
        self.sa = nn.ModuleList(sa)
        glob = cfg.sa_mlp[-1][-1]
        c1, c2 = cfg.sa_mlp[0][-1], cfg.sa_mlp[1][-1]
        # level 3 -> level 2, then level 2 -> level 1 (the candidates)
        self.fp2 = FeaturePropagation(c2 + channels, cfg.fp_mlp[0])
        self.fp1 = FeaturePropagation(c1 + cfg.fp_mlp[0][-1], cfg.fp_mlp[1])
        feat = cfg.fp_mlp[1][-1] + glob
        # first layer of the weight MLP, factorised: A [rel, r] + B f (f is shared by the K neighbours)
        h0 = cfg.head_mlp[0]
        self.weight_point = nn.Linear(4, h0)
        self.weight_feat = nn.Linear(feat, h0, bias=False)
        self.weight_norm = nn.BatchNorm1d(h0)
        self.weight_mlp = SharedMLP(cfg.head_mlp)
        self.weight_out = nn.Linear(cfg.head_mlp[-1], 1)
        self.exist_mlp = SharedMLP([feat] + cfg.head_mlp)
        self.exist_out = nn.Linear(cfg.head_mlp[-1], 1)

    def forward(
        self,
        xyz: torch.Tensor,
        radii: torch.Tensor,
        fps: list[torch.Tensor] | None = None,
        features: torch.Tensor | None = None,
    ) -> Output:
        """xyz (B, N, 3), radii (B, N) [, features (B, N, F)] -> :class:`Output`.

        ``fps`` may hold the three levels' FPS indices (from :func:`fps_levels`);
        they depend only on the points, not on rotations, so training precomputes them.
        ``features`` are the local features when the config asks for them.
        """
        rad0 = radii.unsqueeze(-1)
        if self.cfg.local_features:
            if features is None:
                raise ValueError("this network needs the local features (see network_inputs)")
            feats0 = torch.cat([rad0, features], dim=-1)
        else:
            feats0 = rad0
        f = fps or [None, None, None]
        l1_xyz, l1_f, _ = self.sa[0](xyz, feats0, f[0])
        l2_xyz, l2_f, _ = self.sa[1](l1_xyz, l1_f, f[1])
        l3_xyz, l3_f, _ = self.sa[2](l2_xyz, l2_f, f[2])
        glob = l3_f.max(dim=1).values
        f2 = self.fp2(l2_xyz, l3_xyz, l2_f, l3_f)
        f1 = self.fp1(l1_xyz, l2_xyz, l1_f, f2)
        f1 = torch.cat([f1, glob.unsqueeze(1).expand(-1, f1.shape[1], -1)], dim=-1)  # (B, S, F)
        cfg = self.cfg
        idx, valid = ball_query(cfg.head_radius, cfg.head_nsample, xyz, l1_xyz)
        nb_xyz = gather(xyz, idx)  # (B, S, K, 3)
        nb_r = gather(rad0, idx)  # (B, S, K, 1)
        rel = (nb_xyz - l1_xyz.unsqueeze(2)) / cfg.head_radius
        h = self.weight_point(torch.cat([rel, nb_r], dim=-1)) + self.weight_feat(f1).unsqueeze(2)
        h = torch.relu(self.weight_norm(h.reshape(-1, h.shape[-1])).reshape(h.shape))
        logit = self.weight_out(self.weight_mlp(h)).squeeze(-1)
        logit = logit.masked_fill(~valid, float("-inf"))
        w = torch.softmax(logit, dim=-1)
        centers = (w.unsqueeze(-1) * nb_xyz).sum(2)
        rad = (w * nb_r.squeeze(-1)).sum(2)
        exist = self.exist_out(self.exist_mlp(f1)).squeeze(-1)
        return Output(centers=centers, radii=rad, logits=exist, seeds=l1_xyz)


# ----------------------------------------------------------------------------- input / output
#: number of channels of :func:`local_features`
LOCAL_FEATURES = 3


def canonical_rotation(xyz: np.ndarray) -> np.ndarray:
    """(3, 3) float64 rotation ``R`` whose columns are the principal axes of ``xyz`` (N, 3).

    Axes by decreasing variance; each of the first two points towards the
    positive third moment of the projections (skewness), the third completes
    a right-handed frame.  ``xyz @ R`` is the point set in that frame.
    """
    x = np.asarray(xyz, dtype=np.float64)
    c = x - x.mean(axis=0)
    _, vecs = np.linalg.eigh(c.T @ c)
    axes = vecs[:, ::-1].copy()
    for k in range(2):
        skew = float(np.sum((c @ axes[:, k]) ** 3))
        if skew < 0:
            axes[:, k] = -axes[:, k]
    axes[:, 2] = np.cross(axes[:, 0], axes[:, 1])
    return axes


def local_features(xyz: np.ndarray, radii: np.ndarray, k: int) -> np.ndarray:
    """Rotation-invariant per-point features from the ``k`` nearest balls.

    (N, 3), (N,) -> (N, 3) float32: linearity ``(l1 - l2) / l1`` and planarity
    ``(l2 - l3) / l1`` of the neighbourhood covariance eigenvalues ``l1 >= l2 >= l3``,
    and the relative radius ``r / mean(neighbour r) - 1``.
    """
    from scipy.spatial import cKDTree

    x = np.asarray(xyz, dtype=np.float64)
    r = np.asarray(radii, dtype=np.float64)
    k = max(2, min(k, len(x)))
    _, nb = cKDTree(x).query(x, k=k)
    pts = x[nb]  # (N, k, 3)
    c = pts - pts.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", c, c) / k
    lam = np.linalg.eigvalsh(cov)[:, ::-1]  # descending
    l1 = np.maximum(lam[:, 0], 1e-18)
    lin = (lam[:, 0] - lam[:, 1]) / l1
    plan = (lam[:, 1] - lam[:, 2]) / l1
    rel = r / np.maximum(r[nb].mean(axis=1), 1e-12) - 1.0
    return np.column_stack([lin, plan, rel]).astype(np.float32)


def feature_channels(cfg: ModelConfig) -> int:
    """Number of local-feature channels the network takes."""
    return LOCAL_FEATURES * cfg.feature_scales if cfg.local_features else 0


def multiscale_features(xyz: np.ndarray, radii: np.ndarray, cfg: ModelConfig) -> np.ndarray | None:
    """:func:`local_features` at ``cfg.feature_scales`` scales, concatenated: (N, 3 * scales) or None."""
    if not cfg.local_features:
        return None
    return np.concatenate(
        [local_features(xyz, radii, cfg.local_features * 2**k) for k in range(cfg.feature_scales)], axis=1
    )


def network_inputs(
    xyz: np.ndarray, radii: np.ndarray, cfg: ModelConfig
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Resampled balls -> (points in the network frame (N, 3) float32, features (N, F) float32
    or None, rotation R (3, 3) float64 with network = input @ R)."""
    rot = canonical_rotation(xyz) if cfg.canonical else np.eye(3)
    pts = (np.asarray(xyz, np.float64) @ rot).astype(np.float32)
    return pts, multiscale_features(pts, radii, cfg), rot


def even_subsample(points: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` indices of spatially even points (p >= count), vectorised.

    The coarsest cell size of the ladder ``0.25 * 0.9**k`` whose grid has at
    least ``count`` occupied cells is used; one seeded random point per cell,
    then a seeded random ``count`` of the cells.  Unlike a random subset, the
    result hardly depends on how densely the medial axis was sampled.
    (p, 3) -> (count,) int64.
    """
    p = len(points)
    order = rng.permutation(p)
    pts = points[order]
    lo = pts.min(axis=0)
    for k in range(80):
        h = 0.25 * 0.9**k
        cell = np.floor((pts - lo) / h).astype(np.int64)
        key = (cell[:, 0] * 1_000_003 + cell[:, 1]) * 1_000_033 + cell[:, 2]
        _, first = np.unique(key, return_index=True)
        if len(first) >= count:
            break
    else:
        first = np.arange(p)
    pick = first[np.sort(rng.choice(len(first), size=count, replace=False))] if len(first) > count else first
    return order[pick]


def resample_medial(
    centers: np.ndarray, radii: np.ndarray, count: int, pool: int, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """Exactly ``count`` balls, deterministic from ``seed``.

    A seeded random subset of at most ``pool`` balls, then :func:`even_subsample`;
    with fewer than ``count`` balls, all of them plus seeded repeats.  The
    order is a seeded permutation (FPS in the network starts at index 0).
    (p, 3), (p,) -> (count, 3) float32, (count,) float32.
    """
    p = len(radii)
    if p == 0:
        raise StageError("joints", "pointnet2 needs medial balls, got none")
    centers = np.asarray(centers, np.float64)
    radii = np.asarray(radii, np.float64)
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x9E3779B9]))
    if p < count:
        idx = np.concatenate([np.arange(p), rng.choice(p, size=count - p, replace=True)])
    else:
        sub = np.sort(rng.choice(p, size=pool, replace=False)) if p > pool else np.arange(p)
        idx = sub[even_subsample(centers[sub], count, rng)]
    idx = idx[rng.permutation(len(idx))]
    return centers[idx].astype(np.float32), radii[idx].astype(np.float32)


def resample_many(
    centers: Sequence[np.ndarray], radii: Sequence[np.ndarray], count: int, pool: int, seeds: Sequence[int]
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`resample_medial` of many ball sets: ((n, count, 3) float32, (n, count) float32)."""
    pairs = [resample_medial(c, r, count, pool, s) for c, r, s in zip(centers, radii, seeds)]
    return np.stack([c for c, _ in pairs]), np.stack([r for _, r in pairs])


def fps_numpy(points: np.ndarray, npoint: int) -> np.ndarray:
    """:func:`farthest_point_sample` of one point set in numpy (cheaper for a single shape).

    (N, 3) float32 -> (npoint,) int64, starting at index 0.
    """
    n = len(points)
    npoint = min(npoint, n)
    idx = np.zeros(npoint, dtype=np.int64)
    dist = np.full(n, np.inf, dtype=points.dtype)
    far = 0
    for i in range(npoint):  # sequential by definition; each step is vectorised
        idx[i] = far
        d = points - points[far]
        np.minimum(dist, np.einsum("ij,ij->i", d, d), out=dist)
        far = int(np.argmax(dist))
    return idx


def fps_levels_numpy(xyz: np.ndarray, cfg: ModelConfig) -> list[torch.Tensor]:
    """:func:`fps_levels` of one (N, 3) float32 point set, as (1, S_l) tensors."""
    out = []
    cur = xyz
    for npoint in cfg.sa_npoint:
        idx = fps_numpy(cur, npoint)
        out.append(torch.from_numpy(idx)[None])
        cur = cur[idx]
    return out


def fps_levels(xyz: torch.Tensor, cfg: ModelConfig) -> list[torch.Tensor]:
    """The FPS indices of the three set-abstraction levels for (B, N, 3) points."""
    out = []
    cur = xyz
    for npoint in cfg.sa_npoint:
        idx = farthest_point_sample(cur, npoint)
        out.append(idx)
        cur = gather(cur, idx)
    return out


def nms(
    centers: np.ndarray, radii: np.ndarray, scores: np.ndarray, threshold: float, distance: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Score-weighted non-maximum suppression of the candidates above ``threshold``.

    Greedy in decreasing score: the best remaining candidate absorbs every
    remaining one within ``distance`` of it; the joint is the score-weighted
    mean centre / radius of that group, with the best score.
    centers (S, 3), radii (S,), scores (S,) -> ((j, 3), (j,), (j,)) float64.
    """
    cand = np.flatnonzero(scores >= threshold)
    cand = cand[np.lexsort((cand, -scores[cand]))]
    if len(cand) == 0:
        return np.zeros((0, 3)), np.zeros(0), np.zeros(0)
    c, r, s = centers[cand], radii[cand], scores[cand]
    d = np.linalg.norm(c[:, None, :] - c[None, :, :], axis=-1)
    alive = np.ones(len(cand), dtype=bool)
    out_c, out_r, out_s = [], [], []
    for i in range(len(cand)):  # over candidates above threshold (tens), not points
        if alive[i]:
            group = alive & (d[i] <= distance)
            w = s[group] / s[group].sum()
            out_c.append(w @ c[group])
            out_r.append(float(w @ r[group]))
            out_s.append(float(s[i]))
            alive &= ~group
    return np.asarray(out_c), np.asarray(out_r), np.asarray(out_s)


@dataclass(frozen=True)
class Prediction:
    """centers (j, 3) float64, radii (j,) float64, scores (j,) float64 — after threshold + NMS."""

    centers: np.ndarray
    radii: np.ndarray
    scores: np.ndarray


# ----------------------------------------------------------------------------- weights
@dataclass(frozen=True)
class LoadedModel:
    net: JointNet
    inference: dict[str, Any]
    path: Path


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def save_weights(net: JointNet, path: str | Path, inference: dict[str, Any]) -> Path:
    """Write ``net`` (eval-ready) and its inference defaults; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format": WEIGHTS_FORMAT,
        "model": asdict(net.cfg),
        "inference": dict(inference),
        "state_dict": {k: v.detach().clone() for k, v in net.state_dict().items()},
    }
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(payload, tmp)
    tmp.replace(path)
    return path


def load_weights(path: str | Path | None = None) -> LoadedModel:
    """Load a weights file (None = the shipped one) into an eval-mode network.

    Raises StageError naming the file when it is missing, unreadable, of
    another format or does not fit the architecture it declares.
    """
    p = DEFAULT_WEIGHTS if path is None else Path(path).expanduser()
    if not p.is_file():
        raise StageError(
            "joints",
            f"PointNet++ weights not found: {p} (train them with scripts/train_joints.py, "
            "or choose joints=radius / joints=manual)",
            path=str(p),
        )
    try:
        payload = torch.load(p, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for a damaged file
        raise StageError("joints", f"PointNet++ weights file {p} is corrupt or unreadable: {exc}", path=str(p)) from exc
    if not isinstance(payload, dict) or payload.get("format") != WEIGHTS_FORMAT or "state_dict" not in payload:
        raise StageError("joints", f"PointNet++ weights file {p} is not a format-{WEIGHTS_FORMAT} o3dcage weights file", path=str(p))
    try:
        net = JointNet(ModelConfig(**payload["model"]))
        net.load_state_dict(payload["state_dict"])
    except (TypeError, RuntimeError, KeyError) as exc:
        raise StageError("joints", f"PointNet++ weights file {p} does not match its architecture: {exc}", path=str(p)) from exc
    net.eval()
    return LoadedModel(net=net, inference=dict(payload.get("inference", {})), path=p)


# ----------------------------------------------------------------------------- inference
#: the proper rotations flipping two axes of the principal frame (its sign ambiguity)
FLIPS = np.array([np.diag(d) for d in ([1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1])], dtype=np.float64)


def forward_averaged(
    net: JointNet,
    pts: torch.Tensor,
    radii: torch.Tensor,
    fps: list[torch.Tensor],
    feats: torch.Tensor | None,
    flips: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Candidates of a batch in the network frame, optionally averaged over the 4 axis-pair flips.

    pts (B, N, 3), radii (B, N), fps levels (B, S_l), feats (B, N, F) or None ->
    ((B, S, 3) centres, (B, S) radii, (B, S) scores) float64.  Flips change neither
    the FPS choice nor the rotation-invariant features, so candidate ``j`` of every
    flipped copy is the same seed; centres are flipped back and averaged.
    """
    mats = FLIPS if flips else FLIPS[:1]
    k, b = len(mats), pts.shape[0]
    m = torch.from_numpy(mats).to(pts.dtype)  # (k, 3, 3), symmetric and self-inverse
    x = torch.einsum("bni,kij->kbnj", pts, m).reshape(k * b, *pts.shape[1:])
    rep = [f.repeat(k, 1) for f in fps]
    with torch.no_grad():
        out = net(x, radii.repeat(k, 1), rep, None if feats is None else feats.repeat(k, 1, 1))
    c = out.centers.double().reshape(k, b, -1, 3)
    c = torch.einsum("kbsi,kij->kbsj", c, torch.from_numpy(mats))
    r = out.radii.double().reshape(k, b, -1)
    sc = torch.sigmoid(out.logits.double()).reshape(k, b, -1)
    return c.mean(0).numpy(), r.mean(0).numpy(), sc.mean(0).numpy()


#: seed offset between the resamplings of an ensemble
RESAMPLE_STRIDE = 104729


def run_model(
    model: LoadedModel,
    centers: np.ndarray,
    radii: np.ndarray,
    seed: int,
    flips: bool | None = None,
    resamples: int | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All candidates of one shape: ((S', 3) centres, (S',) radii, (S',) scores), float64.

    ``flips`` averages each candidate over the 4 axis-pair flips; ``resamples``
    runs the network on that many resamplings of the balls (seeds ``seed + k *
    RESAMPLE_STRIDE``) and returns the candidates of all of them (S' = resamples
    x S), which the NMS then merges.  None = the weights' inference defaults.
    """
    cfg = model.net.cfg
    use_flips = bool(model.inference.get("flips", False) if flips is None else flips) and cfg.canonical
    n_res = max(1, int(model.inference.get("resamples", 1) if resamples is None else resamples))
    pts_l, r_l, f_l, rot_l, fps_l = [], [], [], [], []
    for k in range(n_res):
        xyz, r = resample_medial(centers, radii, cfg.points, cfg.pool, seed + k * RESAMPLE_STRIDE)
        pts, feats, rot = network_inputs(xyz, r, cfg)
        pts_l.append(pts), r_l.append(r), f_l.append(feats), rot_l.append(rot)
        fps_l.append(fps_levels_numpy(pts, cfg))
    fps = [torch.cat([f[lvl] for f in fps_l]) for lvl in range(len(fps_l[0]))]
    c, rad, sc = forward_averaged(
        model.net, torch.from_numpy(np.stack(pts_l)), torch.from_numpy(np.stack(r_l)), fps,
        None if f_l[0] is None else torch.from_numpy(np.stack(f_l)), use_flips,
    )
    c = np.concatenate([c[k] @ rot_l[k].T for k in range(n_res)])
    return c, rad.reshape(-1), sc.reshape(-1)


def predict_from_model(
    model: LoadedModel,
    centers: np.ndarray,
    radii: np.ndarray,
    threshold: float | None = None,
    nms_distance: float | None = None,
    seed: int = 0,
) -> Prediction:
    """Joints of one shape; ``None`` thresholds take the values stored with the weights."""
    thr = float(model.inference.get("threshold", 0.5) if threshold is None else threshold)
    dist = float(model.inference.get("nms_distance", 0.06) if nms_distance is None else nms_distance)
    c, r, s = run_model(model, centers, radii, seed)
    jc, jr, js = nms(c, r, s, thr, dist)
    return Prediction(centers=jc, radii=jr, scores=js)


def predict_pointnet2(medial: MedialAxis, cfg: Any, seed: int = 0) -> Prediction:
    """Joint spheres of one shape from its medial balls, with ``cfg`` a JointsConfig.

    Uses ``cfg.weights`` (None = shipped), ``cfg.threshold`` and
    ``cfg.nms_distance`` (None = the values chosen in training, stored with the weights).
    """
    model = load_weights(cfg.weights)
    return predict_from_model(
        model, np.asarray(medial.centers), np.asarray(medial.radii), cfg.threshold, cfg.nms_distance, seed
    )
