"""Humanoid characters (T-pose and A-pose) with exact joint labels.

Coordinates: y up, x to the character's left, z forward; about 1.8 tall with
the feet near y = 0.  Parts: pelvis and torso (rounded boxes), neck (capsule),
head (ellipsoid), upper arm / forearm / hand and thigh / shin / foot per side.
Every part overlaps its neighbour in the tree and no other part, so the union
is one closed genus-0 surface.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .labels import SynthShape
from .primitives import ellipsoid, rounded_box
from .rig import Rig, perpendicular


@dataclass(frozen=True, slots=True)
class HumanoidParams:
    """Proportions relative to a 1.8-tall reference figure (1.0 = reference)."""

    height: float = 1.0
    shoulder_width: float = 1.0
    hip_width: float = 1.0
    arm_length: float = 1.0
    leg_length: float = 1.0
    torso_length: float = 1.0
    neck_length: float = 1.0
    head_size: float = 1.0
    limb_thickness: float = 1.0
    torso_thickness: float = 1.0

    @staticmethod
    def sample(rng: np.random.Generator) -> "HumanoidParams":
        u = lambda lo, hi: float(rng.uniform(lo, hi))  # noqa: E731
        return HumanoidParams(
            height=u(0.9, 1.1),
            shoulder_width=u(0.85, 1.2),
            hip_width=u(0.9, 1.2),
            arm_length=u(0.85, 1.15),
            leg_length=u(0.85, 1.15),
            torso_length=u(0.85, 1.15),
            neck_length=u(0.7, 1.4),
            head_size=u(0.85, 1.15),
            limb_thickness=u(0.8, 1.25),
            torso_thickness=u(0.85, 1.2),
        )


def humanoid_rig(p: HumanoidParams, arm_drop_deg: float = 0.0) -> Rig:
    """Rig of a humanoid with arms straight out sideways, lowered by ``arm_drop_deg``.

    0 gives the T-pose; 30-55 an A-pose.
    """
    th = p.limb_thickness
    rig = Rig()
    leg = p.leg_length
    hip_y = 0.93 * leg
    # torso and pelvis
    pelvis_half = np.array([0.15 * p.hip_width, 0.09, 0.10 * p.torso_thickness])
    pelvis_c = np.array([0.0, hip_y + 0.03, 0.0])
    torso_half = np.array([0.17 * p.shoulder_width, 0.25 * p.torso_length, 0.10 * p.torso_thickness])
    torso_c = np.array([0.0, pelvis_c[1] + 0.04 + torso_half[1] - 0.02, 0.0])
    torso_top = torso_c[1] + torso_half[1]
    waist = rig.node("waist", pelvis_c, None, min(pelvis_half[0], pelvis_half[2]))
    chest = rig.node("chest", [0.0, torso_top - 0.12, 0.0], waist, min(torso_half[0], torso_half[2]))
    rig.solid("pelvis", rounded_box(pelvis_c, pelvis_half, 0.06), waist)
    rig.solid("torso", rounded_box(torso_c, torso_half, 0.06), chest)
    # neck and head
    r_neck = 0.055 * th
    neck = rig.node("neck", [0.0, torso_top - 0.01, 0.0], chest, r_neck)
    neck_top = rig.node("neck_top", [0.0, torso_top + 0.11 * p.neck_length, 0.0], neck, r_neck)
    hr = 0.11 * p.head_size
    head_c = rig.pos(neck_top) + np.array([0.0, 0.9 * hr, 0.0])
    head_top = rig.node("head_top", head_c + np.array([0.0, 0.6 * hr, 0.0]), neck_top, 0.85 * hr)
    rig.limb("neck", neck, neck_top)
    rig.solid("head", ellipsoid(head_c, [0.86 * hr, 1.08 * hr, 0.95 * hr]), head_top)
    rig.joint("neck", "neck", neck)
    # arms
    r_sh, r_el, r_wr = 0.05 * th, 0.043 * th, 0.033 * th
    al = p.arm_length
    for side, sx in (("left", 1.0), ("right", -1.0)):
        sh_pos = np.array([sx * (torso_half[0] + 0.02), torso_top - 0.07, 0.0])
        sh = rig.node(f"{side}_shoulder", sh_pos, chest, r_sh)
        el = rig.node(f"{side}_elbow", sh_pos + [sx * 0.28 * al, 0, 0], sh, r_el)
        wr = rig.node(f"{side}_wrist", sh_pos + [sx * 0.54 * al, 0, 0], el, r_wr)
        tip = rig.node(f"{side}_hand_tip", sh_pos + [sx * 0.72 * al, 0, 0], wr, 0.02 * th)
        rig.limb(f"{side}_upper_arm", sh, el)
        rig.limb(f"{side}_forearm", el, wr)
        hand_c = 0.5 * (rig.pos(wr) + rig.pos(tip))
        rig.solid(f"{side}_hand", rounded_box(hand_c, [0.09 * al + 0.03 * th, 0.02 * th, 0.045 * th], 0.018 * th), tip)
        rig.joint(f"{side}_shoulder", "shoulder", sh)
        rig.joint(f"{side}_elbow", "elbow", el)
        rig.joint(f"{side}_wrist", "wrist", wr)
        if arm_drop_deg:
            rig.bend(sh, [0.0, 0.0, sx], -np.deg2rad(arm_drop_deg))
    # legs
    r_hip, r_kn, r_an = 0.075 * th, 0.052 * th, 0.038 * th
    hip_x = max(0.09 * p.hip_width, r_hip + 0.02)
    for side, sx in (("left", 1.0), ("right", -1.0)):
        hip = rig.node(f"{side}_hip", [sx * hip_x, hip_y, 0.0], waist, r_hip)
        knee = rig.node(f"{side}_knee", [sx * hip_x, hip_y - 0.41 * leg, 0.0], hip, r_kn)
        ank_y = max(0.09 * leg, r_an + 0.01)
        ankle = rig.node(f"{side}_ankle", [sx * hip_x, ank_y, 0.0], knee, r_an)
        toe = rig.node(f"{side}_toe", [sx * hip_x, 0.035 * th, 0.17 * leg], ankle, 0.033 * th)
        rig.limb(f"{side}_thigh", hip, knee)
        rig.limb(f"{side}_shin", knee, ankle)
        rig.limb(f"{side}_foot", ankle, toe)
        rig.joint(f"{side}_hip", "hip", hip)
        rig.joint(f"{side}_knee", "knee", knee)
        rig.joint(f"{side}_ankle", "ankle", ankle)
    rig.scale(p.height)
    return rig


def pose_humanoid(rig: Rig, rng: np.random.Generator, amount: float = 1.0) -> None:
    """Random bends at the humanoid's joints (distal chain rotated about each joint).

    ``amount`` scales every angle range (0 = no bends).
    """
    deg = lambda lo, hi: np.deg2rad(rng.uniform(lo, hi)) * amount  # noqa: E731
    up = np.array([0.0, 1.0, 0.0])
    for side, sx in (("left", 1.0), ("right", -1.0)):
        sh, el, wr = (rig.index(f"{side}_{n}") for n in ("shoulder", "elbow", "wrist"))
        hip, knee, ankle = (rig.index(f"{side}_{n}") for n in ("hip", "knee", "ankle"))
        # shoulder: swing forward/back about the vertical axis, and a little up/down
        rig.bend(sh, up, sx * deg(-35, 35))
        rig.bend(sh, rig.pos(el) - rig.pos(sh), deg(-60, 60))  # twist of the whole arm
        arm_dir = rig.pos(el) - rig.pos(sh)
        # elbow flexes about an axis perpendicular to the upper arm (random twist)
        rig.bend(el, perpendicular(arm_dir, rng), deg(0, 100))
        rig.bend(wr, perpendicular(rig.pos(wr) - rig.pos(el), rng), deg(0, 40))
        # hips: flex forward/back and a little abduction; knees flex backwards
        rig.bend(hip, [1.0, 0.0, 0.0], deg(-50, 30))
        rig.bend(hip, [0.0, 0.0, sx], deg(0, 20))
        thigh = rig.pos(knee) - rig.pos(hip)
        lateral = np.cross(thigh, [0.0, 0.0, 1.0])
        rig.flex(knee, lateral, deg(0, 90), np.array([0.0, 0.0, -1.0]))
        rig.bend(ankle, lateral, deg(-25, 25))
    neck = rig.index("neck")
    rig.bend(neck, perpendicular(up, rng), deg(0, 25))


def tpose_character(seed: int = 0, segments: int = 32) -> SynthShape:
    """A deterministic, watertight T-pose humanoid, about 1.8 tall, feet at y ~ 0.

    Proportions are drawn from ``seed``; no bends, no global rotation.
    Joints: neck, shoulders, elbows, wrists, hips, knees, ankles (13).
    """
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x7105E]))
    rig = humanoid_rig(HumanoidParams.sample(rng), 0.0)
    return rig.build(f"tpose_{seed:06d}", "humanoid", seed, segments=segments, spacing=0.012 * rig.bone_length())
