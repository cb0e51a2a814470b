"""Joint detection metrics: matched precision / recall / F1, localisation, CD-Con / HD-Con.

* **Matching.**  Predicted and ground-truth joints are matched one-to-one
  (``scipy.optimize.linear_sum_assignment`` on the centre distances); a pair is
  a true positive when its distance is at most ``tolerance`` (unit space).
  Precision = TP / predicted, recall = TP / ground truth, F1 their harmonic
  mean; totals are micro-averaged (summed TP / predicted / truth counts).
  Localisation error = mean centre distance over true positives.
* **CD-Con / HD-Con** (the reference paper's Table 1): both joint sets are
  turned into the union of their spheres; each union's boundary is sampled
  (Fibonacci points on every sphere, minus those inside another sphere) and
  the symmetric Chamfer distance (mean of the two mean nearest distances) and
  the Hausdorff distance (max of the two max nearest distances) are measured.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from o3dcage.geometry.sphere_union import chamfer_hausdorff, fibonacci_union_boundary


@dataclass(frozen=True, slots=True)
class MatchCounts:
    tp: int
    predicted: int
    truth: int
    #: sum of the true positives' centre distances
    error_sum: float


def match_joints(pred: np.ndarray, truth: np.ndarray, tolerance: float) -> MatchCounts:
    """One-to-one matching of (p, 3) predicted and (t, 3) true centres within ``tolerance``."""
    pred = np.asarray(pred, dtype=np.float64).reshape(-1, 3)
    truth = np.asarray(truth, dtype=np.float64).reshape(-1, 3)
    if len(pred) == 0 or len(truth) == 0:
        return MatchCounts(0, len(pred), len(truth), 0.0)
    d = np.linalg.norm(pred[:, None, :] - truth[None, :, :], axis=-1)
    # pairs beyond the tolerance cost more than any set of valid pairs can save
    cost = np.where(d <= tolerance, d, 1e3 + d)
    rows, cols = linear_sum_assignment(cost)
    ok = d[rows, cols] <= tolerance
    return MatchCounts(int(ok.sum()), len(pred), len(truth), float(d[rows, cols][ok].sum()))


def summarize(counts: list[MatchCounts]) -> dict[str, float]:
    """Micro-averaged precision, recall, F1 and mean localisation error of many shapes."""
    tp = sum(c.tp for c in counts)
    npred = sum(c.predicted for c in counts)
    ntrue = sum(c.truth for c in counts)
    precision = tp / npred if npred else 0.0
    recall = tp / ntrue if ntrue else 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0
    err = sum(c.error_sum for c in counts) / tp if tp else float("nan")
    return {
        "shapes": len(counts),
        "tp": tp,
        "predicted": npred,
        "truth": ntrue,
        "precision": precision,
        "recall": recall,
        "f1": f1,
        "loc_error": err,
    }


def sphere_cd_hd(
    pred_c: np.ndarray, pred_r: np.ndarray, true_c: np.ndarray, true_r: np.ndarray, per_sphere: int = 200
) -> tuple[float, float]:
    """(CD-Con, HD-Con) between two unions of spheres; (nan, nan) when either is empty."""
    a = fibonacci_union_boundary(pred_c, pred_r, per_sphere)
    b = fibonacci_union_boundary(true_c, true_r, per_sphere)
    if len(a) == 0 or len(b) == 0:
        return float("nan"), float("nan")
    return chamfer_hausdorff(a, b)
