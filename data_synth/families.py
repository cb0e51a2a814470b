"""Procedural shape families with exact joint labels, and ``make_shape``.

Each generator draws proportions from ``rng``, builds a :class:`~data_synth.rig.Rig`,
bends it at its joints by random angles scaled by ``pose`` and returns it.
``make_shape`` adds a random global rotation and retries (with a derived seed
and gentler bends) until the posed parts keep clear of each other and the union
is one closed genus-0 surface, so a given ``(family, seed)`` always yields the
same bytes.
"""
from __future__ import annotations

import zlib
from typing import Callable

import numpy as np

from .character import HumanoidParams, humanoid_rig, pose_humanoid
from .labels import SynthShape
from .primitives import ellipsoid, rounded_box, sphere_hull
from .rig import PoseError, Rig, perpendicular, random_rotation, rotation_about

Generator = Callable[[np.random.Generator, float], Rig]


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _deg(rng: np.random.Generator, lo: float, hi: float, pose: float) -> float:
    return float(np.deg2rad(rng.uniform(lo, hi)) * pose)


# --------------------------------------------------------------------------- humanoid
def humanoid(rng: np.random.Generator, pose: float) -> Rig:
    """T-pose or A-pose humanoid with varied proportions and bent limbs."""
    params = HumanoidParams.sample(rng)
    drop = 0.0 if rng.uniform() < 0.5 else _u(rng, 25.0, 55.0)
    rig = humanoid_rig(params, drop)
    pose_humanoid(rig, rng, pose)
    return rig


# --------------------------------------------------------------------------- hand
def hand(rng: np.random.Generator, pose: float) -> Rig:
    """Palm (rounded box), wrist stub, four fingers of three phalanges, two-joint thumb.

    y along the fingers, x across the palm (thumb side +x), z out of the palm's back.
    Joints: wrist, and a ``knuckle`` at every finger / thumb joint (14).
    """
    rig = Rig()
    w, hgt, th = 0.045 * _u(rng, 0.9, 1.15), 0.05 * _u(rng, 0.9, 1.15), 0.014 * _u(rng, 0.85, 1.2)
    fr = 0.0085 * _u(rng, 0.85, 1.1)
    arm_end = rig.node("forearm_end", [0.0, -hgt - 0.05 * _u(rng, 0.6, 1.2), 0.0], None, 1.1 * th)
    wrist = rig.node("wrist", [0.0, -hgt + 0.005, 0.0], arm_end, 1.05 * th)
    palm = rig.node("palm", [0.0, 0.0, 0.0], wrist, th)
    rig.solid("palm", rounded_box([0.0, 0.0, 0.0], [w, hgt, th], min(0.012, th)), palm)
    rig.limb("forearm", arm_end, wrist)
    rig.joint("wrist", "wrist", wrist)
    length = _u(rng, 0.85, 1.15)
    rel = (0.92, 1.0, 0.95, 0.78)  # index, middle, ring, little
    xs = np.linspace(w - fr - 0.002, -(w - fr - 0.002), 4)
    spread = _u(rng, 0.0, 1.0)
    for k, (fname, rl, x) in enumerate(zip(("index", "middle", "ring", "little"), rel, xs)):
        seg = np.array([0.045, 0.028, 0.021]) * length * rl
        radii = np.array([1.0, 0.92, 0.84, 0.75]) * fr
        base = np.array([x, hgt - 0.006, 0.0])
        ids = [rig.node(f"{fname}_mcp", base, palm, radii[0])]
        for s, jn in enumerate(("pip", "dip", "tip")):
            ids.append(rig.node(f"{fname}_{jn}", rig.pos(ids[-1]) + [0.0, seg[s], 0.0], ids[-1], radii[s + 1]))
        for s in range(3):
            rig.limb(f"{fname}_{s + 1}", ids[s], ids[s + 1])
        for s, jn in enumerate(("mcp", "pip", "dip")):
            rig.joint(f"{fname}_{jn}", "knuckle", ids[s])
        # splay (fan outwards), then curl towards the palm side (-z)
        rig.bend(ids[0], [0.0, 0.0, 1.0], np.deg2rad((1.5 - k) * 6.0 * spread) + _deg(rng, -3, 3, pose))
        for s, hi in enumerate((60.0, 70.0, 45.0)):
            axis = np.cross(rig.pos(ids[s + 1]) - rig.pos(ids[s]), [0.0, 0.0, 1.0])
            rig.flex(ids[s], axis, _deg(rng, 0.0, hi, pose), np.array([0.0, 0.0, -1.0]))
    # thumb: from the palm's lower thumb-side corner, pointing up and out
    tr = 1.2 * fr
    cmc = rig.node("thumb_cmc", [w - 0.6 * tr, -0.25 * hgt, -0.2 * th], palm, tr)
    direction = np.array([0.75, 0.66, -0.1])
    direction /= np.linalg.norm(direction)
    seg = np.array([0.04, 0.032, 0.025]) * length
    ids = [cmc]
    for s, jn in enumerate(("mcp", "ip", "tip")):
        ids.append(rig.node(f"thumb_{jn}", rig.pos(ids[-1]) + direction * seg[s], ids[-1], tr * (0.92 - 0.08 * s)))
    for s in range(3):
        rig.limb(f"thumb_{s + 1}", ids[s], ids[s + 1])
    for s, jn in enumerate(("cmc", "mcp", "ip")):
        rig.joint(f"thumb_{jn}", "knuckle", ids[s])
    rig.bend(cmc, [0.0, 1.0, 0.0], _deg(rng, 0.0, 40.0, pose))  # opposition, towards the palm side
    for s, hi in ((1, 45.0), (2, 60.0)):
        axis = np.cross(rig.pos(ids[s + 1]) - rig.pos(ids[s]), [0.0, 0.0, 1.0])
        rig.flex(ids[s], axis, _deg(rng, 0.0, hi, pose), np.array([0.0, 0.0, -1.0]))
    # wrist flex and deviation: the whole hand turns about the wrist
    rig.bend(wrist, [1.0, 0.0, 0.0], _deg(rng, -35.0, 35.0, pose))
    rig.bend(wrist, [0.0, 0.0, 1.0], _deg(rng, -15.0, 15.0, pose))
    if rng.uniform() < 0.5:  # a left hand
        rig.transform(np.diag([-1.0, 1.0, 1.0]))
    return rig


# --------------------------------------------------------------------------- quadruped
def quadruped(rng: np.random.Generator, pose: float) -> Rig:
    """Body capsule, neck and head, four three-segment legs, three-segment tail.

    z forward, y up. Joints: neck, head, shoulders/hips, knees, ankles/hocks, tail root.
    """
    rig = Rig()
    L = 0.75 * _u(rng, 0.8, 1.25)
    leg_h = 0.55 * _u(rng, 0.7, 1.3)
    rb = 0.14 * _u(rng, 0.8, 1.2)
    h = leg_h + 0.6 * rb
    back = rig.node("pelvis", [0.0, h, -L / 2], None, rb * 0.95)
    front = rig.node("chest", [0.0, h, L / 2], back, rb)
    rig.limb("body", back, front)
    # neck and head
    rn = 0.5 * rb * _u(rng, 0.8, 1.1)
    neck = rig.node("neck", rig.pos(front) + [0.0, 0.35 * rb, 0.55 * rb], front, rn)
    nlen = 0.32 * _u(rng, 0.6, 1.4)
    ndir = np.array([0.0, np.sin(np.deg2rad(_u(rng, 30, 70))), 0.0])
    ndir[2] = np.sqrt(1.0 - ndir[1] ** 2)
    poll = rig.node("poll", rig.pos(neck) + nlen * ndir, neck, 0.85 * rn)
    rig.limb("neck", neck, poll)
    hl = 0.22 * _u(rng, 0.8, 1.25)
    snout = rig.node("snout", rig.pos(poll) + [0.0, -0.3 * hl, hl], poll, 0.6 * rn)
    rig.limb("head", poll, snout, 1.15 * rn, 0.6 * rn)
    rig.joint("neck", "neck", neck)
    rig.joint("head", "neck", poll)
    # legs
    rl = 0.28 * rb * _u(rng, 0.8, 1.2)
    lx = max(0.55 * rb, rl + 0.02)
    for end, z, root, kinds in (
        ("front", L / 2 - 0.1 * rb, front, ("shoulder", "knee", "ankle")),
        ("hind", -L / 2 + 0.1 * rb, back, ("hip", "knee", "hock")),
    ):
        for side, sx in (("left", 1.0), ("right", -1.0)):
            top = rig.node(f"{end}_{side}_{kinds[0]}", [sx * lx, h - 0.3 * rb, z], root, rl * 1.15)
            mid = rig.node(f"{end}_{side}_knee", [sx * lx, h - 0.3 * rb - 0.45 * leg_h, z], top, rl)
            low = rig.node(f"{end}_{side}_{kinds[2]}", [sx * lx, 0.18 * leg_h, z], mid, 0.8 * rl)
            foot = rig.node(f"{end}_{side}_foot", [sx * lx, 0.7 * rl, z + 0.06 * leg_h], low, 0.75 * rl)
            rig.limb(f"{end}_{side}_upper", top, mid)
            rig.limb(f"{end}_{side}_lower", mid, low)
            rig.limb(f"{end}_{side}_foot", low, foot)
            for n, kind in zip((top, mid, low), kinds):
                rig.joint(rig.name(n), kind, n)
            rig.bend(top, [1.0, 0.0, 0.0], _deg(rng, -30.0, 30.0, pose))
            sign = 1.0 if end == "front" else -1.0  # front knees forward, hind hocks back
            rig.flex(mid, [1.0, 0.0, 0.0], _deg(rng, 0.0, 50.0, pose), np.array([0.0, 0.0, -sign]))
            rig.flex(low, [1.0, 0.0, 0.0], _deg(rng, 0.0, 40.0, pose), np.array([0.0, 0.0, sign]))
    # tail
    rt = 0.22 * rb * _u(rng, 0.8, 1.3)
    tlen = 0.45 * _u(rng, 0.5, 1.3)
    prev = rig.node("tail_root", rig.pos(back) + [0.0, 0.4 * rb, -0.75 * rb], back, rt)
    rig.joint("tail_root", "tail_root", prev)
    chain = [prev]
    for s in range(3):
        q = rig.node(f"tail_{s + 1}", rig.pos(prev) + [0.0, -0.25 * tlen / 3, -tlen / 3], prev, rt * (0.85 - 0.2 * s))
        rig.limb(f"tail_{s + 1}", prev, q)
        chain.append(q)
        prev = q
    for s in range(2):
        rig.joint(f"tail_bend_{s + 1}", "tail", chain[s + 1])
    for s in range(3):
        d = rig.pos(chain[s + 1]) - rig.pos(chain[s])
        rig.bend(chain[s], perpendicular(d, rng), _deg(rng, 0.0, 40.0, pose))
    rig.bend(neck, [1.0, 0.0, 0.0], _deg(rng, -20.0, 20.0, pose))
    rig.bend(poll, [1.0, 0.0, 0.0], _deg(rng, -30.0, 30.0, pose))
    return rig


# --------------------------------------------------------------------------- octopus
def octopus(rng: np.random.Generator, pose: float) -> Rig:
    """Radial shape: an ellipsoid mantle with k (3-8) bent, tapering arms.

    Joints: ``arm_root`` where each arm leaves the body, ``arm_bend`` at each arm joint.
    """
    rig = Rig()
    k = int(rng.integers(3, 9))
    R = 0.2 * _u(rng, 0.8, 1.2)
    body = rig.node("body", [0.0, 0.0, 0.0], None, R)
    top = rig.node("mantle_top", [0.0, 1.3 * R, 0.0], body, 0.7 * R)
    rig.solid("mantle", ellipsoid([0.0, 0.35 * R, 0.0], [R, 1.35 * R, R]), top)
    ring = 0.65 * R
    r0 = min(0.3 * R * _u(rng, 0.8, 1.1), 0.42 * ring * np.sin(np.pi / k))
    nseg = int(rng.integers(3, 5))
    phase = _u(rng, 0.0, 2 * np.pi)
    for a in range(k):
        t = phase + 2 * np.pi * a / k
        out = np.array([np.cos(t), 0.0, np.sin(t)])
        droop = np.deg2rad(_u(rng, 10.0, 60.0))
        d = np.cos(droop) * out + np.array([0.0, -np.sin(droop), 0.0])
        length = 0.9 * _u(rng, 0.7, 1.3)
        root = rig.node(f"arm{a}_root", out * ring + [0.0, -0.35 * R, 0.0], body, r0)
        ids = [root]
        for s in range(nseg):
            r = r0 * (1.0 - 0.75 * (s + 1) / nseg)
            ids.append(rig.node(f"arm{a}_{s + 1}", rig.pos(ids[-1]) + d * length / nseg, ids[-1], r))
            rig.limb(f"arm{a}_{s + 1}", ids[-2], ids[-1])
        rig.joint(f"arm{a}_root", "arm_root", root)
        for s in range(1, nseg):
            rig.joint(f"arm{a}_bend{s}", "arm_bend", ids[s])
        for s in range(nseg):
            direction = rig.pos(ids[s + 1]) - rig.pos(ids[s])
            hi = 20.0 if s == 0 else 55.0
            rig.bend(ids[s], perpendicular(direction, rng), _deg(rng, 0.0, hi, pose))
    return rig


# --------------------------------------------------------------------------- chair / table
def _legs(rig: Rig, rng: np.random.Generator, seat: int, cx: float, cz: float, y_top: float,
          height: float, r_leg: float, splay: float, square: bool, prefix: str = "") -> None:
    for name, sx, sz in (("front_left", 1, 1), ("front_right", -1, 1), ("back_left", 1, -1), ("back_right", -1, -1)):
        top = rig.node(f"{prefix}{name}_leg_top", [sx * cx, y_top, sz * cz], seat, r_leg)
        foot_pos = np.array([sx * (cx + splay), y_top - height, sz * (cz + splay)])
        foot = rig.node(f"{prefix}{name}_foot", foot_pos, top, r_leg * 0.9)
        if square:
            c = 0.5 * (rig.pos(top) + foot_pos)
            d = foot_pos - rig.pos(top)
            axis = np.cross([0.0, -1.0, 0.0], d)
            ang = np.arccos(np.clip(-d[1] / np.linalg.norm(d), -1, 1))
            rot = rotation_about(axis, ang) if np.linalg.norm(axis) > 1e-12 else np.eye(3)
            half = [r_leg, 0.5 * np.linalg.norm(d) + 0.5 * r_leg, r_leg]
            rig.solid(f"{prefix}{name}_leg", rounded_box(c, half, 0.35 * r_leg, rot), foot)
        else:
            rig.limb(f"{prefix}{name}_leg", top, foot)
        rig.joint(f"{prefix}{name}_leg_seat", "leg_seat", top)


def chair(rng: np.random.Generator, pose: float) -> Rig:
    """Seat, four legs (round or square, maybe splayed) and a backrest panel.

    Joints: ``leg_seat`` at each leg-seat junction, ``back_seat`` where the back meets the seat.
    """
    rig = Rig()
    w, d = 0.22 * _u(rng, 0.85, 1.2), 0.21 * _u(rng, 0.85, 1.2)
    t = 0.025 * _u(rng, 0.8, 1.4)
    h = 0.45 * _u(rng, 0.8, 1.2)
    seat = rig.node("seat", [0.0, h, 0.0], None, t)
    rig.solid("seat", rounded_box([0.0, h, 0.0], [w, t, d], 0.6 * t), seat)
    r_leg = min(0.018 * _u(rng, 0.8, 1.4), 0.6 * t)
    inset = r_leg + 0.01
    # leg tops a little inside the seat: a ball centred on a face plane makes booleans degenerate
    _legs(rig, rng, seat, w - inset, d - inset, h - 0.7 * t, h - 0.7 * t - r_leg, r_leg,
          _u(rng, 0.0, 0.05), bool(rng.uniform() < 0.5))
    bt = 0.8 * t * _u(rng, 0.8, 1.2)
    bh = 0.42 * _u(rng, 0.7, 1.3)
    bw = w * _u(rng, 0.75, 1.0)
    # the panel stands a little in front of the seat's rear face (no coplanar faces) and its
    # lower face is inside the seat, above the leg tops
    bz = -d + 1.2 * bt
    back_low = rig.node("back_seat", [0.0, h + 0.5 * t, bz], seat, bt)
    back_top = rig.node("back_top", [0.0, h + bh - 0.25 * t, bz], back_low, bt)
    c = np.array([0.0, h + 0.25 * t + 0.5 * bh, bz])
    rig.solid("back", rounded_box(c, [bw, 0.5 * bh, bt], 0.8 * bt), back_top)
    rig.joint("back_seat", "back_seat", back_low)
    rig.bend(back_low, [1.0, 0.0, 0.0], -np.deg2rad(_u(rng, 0.0, 20.0)) * max(pose, 0.0))
    return rig


def table(rng: np.random.Generator, pose: float) -> Rig:
    """Table top with four legs, or a pedestal column on three-four feet.

    Joints: ``leg_seat`` where legs / column meet the top, ``knuckle``-free; pedestal
    feet meet the column at a ``leg_seat`` too.
    """
    rig = Rig()
    w, d = 0.5 * _u(rng, 0.6, 1.3), 0.32 * _u(rng, 0.6, 1.3)
    t = 0.025 * _u(rng, 0.8, 1.5)
    h = 0.7 * _u(rng, 0.7, 1.2)
    top = rig.node("top", [0.0, h, 0.0], None, t)
    rig.solid("top", rounded_box([0.0, h, 0.0], [w, t, d], 0.6 * t), top)
    if rng.uniform() < 0.7:
        r_leg = min(0.022 * _u(rng, 0.8, 1.5), 0.9 * t)
        inset = r_leg + 0.03 * _u(rng, 0.3, 1.5)
        _legs(rig, rng, top, w - inset, d - inset, h - 0.6 * t, h - 0.6 * t - r_leg, r_leg,
              _u(rng, 0.0, 0.04), bool(rng.uniform() < 0.5))
    else:
        rc = 0.045 * _u(rng, 0.7, 1.3)
        col_top = rig.node("column_top", [0.0, h - 0.6 * t, 0.0], top, rc)
        base_y = 0.06 * _u(rng, 0.7, 1.3)
        col_low = rig.node("column_base", [0.0, base_y, 0.0], col_top, rc)
        rig.limb("column", col_top, col_low)
        rig.joint("column_top", "leg_seat", col_top)
        nf = int(rng.integers(3, 5))
        rf = 0.55 * rc
        reach = min(w, d) * _u(rng, 0.6, 0.9)
        ph = _u(rng, 0.0, 2 * np.pi)
        for f in range(nf):
            a = ph + 2 * np.pi * f / nf
            tip = rig.node(f"foot{f}", [reach * np.cos(a), rf, reach * np.sin(a)], col_low, rf)
            rig.limb(f"foot{f}", col_low, tip, rc * 0.9, rf)
        rig.joint("column_base", "leg_seat", col_low)
    return rig


# --------------------------------------------------------------------------- airplane
def airplane(rng: np.random.Generator, pose: float) -> Rig:
    """Fuselage (rounded cones), two tapered swept wings, two tailplanes and a fin.

    z forward, y up.  Each lifting surface is the hull of four balls (a rounded,
    tapered, swept slab) whose root chord stays parallel to the fuselage.
    Joints: ``wing_root`` for wings and tailplanes, ``fin_root`` for the fin.
    """
    rig = Rig()
    L = 1.0 * _u(rng, 0.8, 1.2)
    rf = 0.055 * _u(rng, 0.8, 1.3)
    tail = rig.node("tail", [0.0, 0.0, -L / 2], None, 0.55 * rf)
    mid = rig.node("fuselage_mid", [0.0, 0.0, 0.1 * L], tail, rf)
    nose = rig.node("nose", [0.0, 0.0, L / 2], mid, 0.45 * rf)
    rig.limb("fuselage_rear", tail, mid, 0.55 * rf, rf)
    rig.limb("fuselage_front", mid, nose, rf, 0.45 * rf)
    span = 0.55 * _u(rng, 0.7, 1.3)
    chord = 0.16 * _u(rng, 0.7, 1.3)
    taper = _u(rng, 0.35, 1.0)
    wt = min(0.012 * _u(rng, 0.8, 1.4), 0.25 * rf)
    wz = _u(rng, -0.05, 0.12) * L
    wy = _u(rng, -0.5, 0.5) * rf
    sweep = _u(rng, 0.0, 35.0)
    dihedral = _u(rng, -5.0, 10.0)
    fwd = np.array([0.0, 0.0, 1.0])

    def surface(name: str, kind: str, root_pos: np.ndarray, out: np.ndarray, up: np.ndarray, length: float,
                chord_: float, taper_: float, sweep_deg: float, lift_deg: float, thick: float, parent: int) -> int:
        out = out / np.linalg.norm(out)
        tip_pos = root_pos + length * (out - np.tan(np.deg2rad(sweep_deg)) * fwd + np.tan(np.deg2rad(lift_deg)) * up)
        root = rig.node(f"{name}_root", root_pos, parent, thick)
        tip = rig.node(f"{name}_tip", tip_pos, root, 0.7 * thick)
        inset = 0.3 * float(np.linalg.norm(root_pos[:2]))  # reach into the fuselage
        hr = max(0.5 * chord_ - thick, 0.0)
        ht = max(0.5 * chord_ * taper_ - 0.7 * thick, 0.0)
        inner = root_pos - inset * out
        centers = [inner + hr * fwd, inner - hr * fwd, tip_pos + ht * fwd, tip_pos - ht * fwd]
        rig.solid(name, sphere_hull(centers, [thick, thick, 0.7 * thick, 0.7 * thick]), tip)
        rig.joint(f"{name}_root", kind, root, thick)
        return root

    up = np.array([0.0, 1.0, 0.0])
    root_x = 0.9 * np.sqrt(rf**2 - wy**2)
    for side, sx in (("left", 1.0), ("right", -1.0)):
        out = np.array([sx, 0.0, 0.0])
        root = surface(f"{side}_wing", "wing_root", np.array([sx * root_x, wy, wz]), out, up, span, chord, taper,
                       sweep, dihedral, wt, mid)
        rig.bend(root, [0.0, 0.0, sx], _deg(rng, -6.0, 6.0, pose))
    tz = -L / 2 + 0.12 * L
    ts = span * _u(rng, 0.25, 0.4)
    tr = 0.55 * rf
    tt = min(0.8 * wt, 0.2 * tr)
    for side, sx in (("left", 1.0), ("right", -1.0)):
        out = np.array([sx, 0.0, 0.0])
        surface(f"{side}_tailplane", "wing_root", np.array([sx * 0.8 * tr, -0.35 * tr, tz]), out, up, ts,
                chord * 0.6, taper, 0.8 * sweep, _u(rng, -3.0, 8.0), tt, tail)
    surface("fin", "fin_root", np.array([0.0, 0.8 * tr, tz]), up, np.array([1.0, 0.0, 0.0]),
            ts * _u(rng, 0.8, 1.2), chord * 0.7, taper, _u(rng, 10.0, 45.0), 0.0, tt, tail)
    return rig


GENERATORS: dict[str, Generator] = {
    "humanoid": humanoid,
    "hand": hand,
    "quadruped": quadruped,
    "octopus": octopus,
    "chair": chair,
    "table": table,
    "airplane": airplane,
}

#: every family name, in a fixed order
FAMILIES: tuple[str, ...] = tuple(GENERATORS)

#: skeleton edges are subdivided to at most this fraction of the total bone length
SKELETON_SPACING = 0.012

#: default circular segments per family (fewer parts -> finer primitives)
SEGMENTS: dict[str, int] = {
    "humanoid": 32, "hand": 36, "quadruped": 36, "octopus": 32, "chair": 48, "table": 48, "airplane": 40,
}


def make_shape(
    family: str,
    seed: int,
    rotate: bool = True,
    pose: float = 1.0,
    segments: int | None = None,
    max_attempts: int = 12,
) -> SynthShape:
    """A closed, genus-0, labelled shape of ``family``, deterministic from ``seed``.

    rotate: apply a uniformly random global rotation; pose: scale of the random
    joint bends (0 = rest pose); segments: circular segments of the primitives
    (None = the family's default in ``SEGMENTS``, chosen for ~4-10k triangles).
    Raises ValueError for an unknown family, PoseError when no attempt gave a
    valid shape (message names the last collision).
    """
    if family not in GENERATORS:
        raise ValueError(f"unknown family {family!r}; choose from {', '.join(FAMILIES)}")
    gen = GENERATORS[family]
    segs = SEGMENTS[family] if segments is None else int(segments)
    tag = zlib.crc32(family.encode("ascii"))
    last: PoseError | None = None
    for attempt in range(max_attempts):
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), tag, attempt]))
        rig = gen(rng, pose * (0.8**attempt))
        if rotate:
            rig.transform(random_rotation(rng))
        name = f"{family}_{int(seed):06d}"
        try:
            return rig.build(name, family, seed, segments=segs, spacing=SKELETON_SPACING * rig.bone_length())
        except PoseError as exc:
            last = exc
    raise PoseError(f"{family} seed {seed}: no valid pose in {max_attempts} attempts; last: {last}")
