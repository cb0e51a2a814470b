"""The parts and split methods: convex pieces pushed out and re-welded.

Every convex piece of the coarse cage becomes the hull of the mesh points
nearest to it (``split``: pieces whose hull strays far from their points are
cut in two first), pushed out by Δd, and the pieces are re-welded with a
manifold3d union (:mod:`o3dcage.inflate.parts`) — watertight and free of
self-intersections by construction; the probe repairs what the union misses
(seams, cavities) by giving the points it finds to the piece of the face
nearest to them.
"""
from __future__ import annotations

import numpy as np

from o3dcage.config import InflateConfig, PiecePlanes
from o3dcage.inflate.anchors import nearest_face_pairs
from o3dcage.inflate.built import BuiltCage, InflationInputs, PartsFacts, RepairRound
from o3dcage.inflate.clean import tidy_cage
from o3dcage.inflate.parts import CachedSolid, Piece, coarse_pieces, inflate_piece, split_concave, support_planes, unite_pieces
from o3dcage.inflate.probe import cage_self_crossings
from o3dcage.records import Cage


def build_parts(inputs: InflationInputs, cfg: InflateConfig) -> BuiltCage:
    """Parts inflation; when manifold3d's simplification of the weld leaves the
    union crossing itself, the weld is redone without it (the same pieces when
    it is the first weld, else the whole pass)."""
    return _build(inputs, cfg, split_depth=0)


def build_split(inputs: InflationInputs, cfg: InflateConfig) -> BuiltCage:
    """Parts inflation with concave pieces split (``cfg.split.depth`` cuts)."""
    return _build(inputs, cfg, split_depth=cfg.split.depth)


def _build(inputs: InflationInputs, cfg: InflateConfig, split_depth: int) -> BuiltCage:
    built = _build_once(inputs, cfg, cfg.parts.weld_simplify * inputs.diag, split_depth)
    redone = built.facts.weld_simplify == 0.0  # its first weld crossed: the rest was welded plainly
    if cfg.parts.weld_simplify > 0 and not redone and len(cage_self_crossings(built.cage.vertices, built.cage.faces)):
        # a later (repair) weld crossed itself: the whole pass again without the simplification
        again = _build_once(inputs, cfg, 0.0, split_depth)
        facts = PartsFacts(again.facts.repair_history, again.facts.pieces, weld_simplify=0.0)
        built = BuiltCage(again.cage, again.repair_rounds, facts)
    return built


def _supported_pieces(inputs: InflationInputs, cfg: InflateConfig, margin: float, split_depth: int) -> list[Piece]:
    """The coarse cage's convex pieces, each pushed out (by ``margin``) to the mesh
    points nearest to its faces, concave ones split first (``split_depth`` > 0)."""
    coarse, face_part, points = inputs.coarse, inputs.face_part, inputs.points
    angle = cfg.parts.piece_angle
    pieces = coarse_pieces(coarse.cage.vertices, coarse.cage.faces, face_part, angle)
    index = {piece.part: k for k, piece in enumerate(pieces)}
    # every point supports the piece of the coarse face nearest to it (among parts with a piece)
    with_piece = np.isin(np.asarray(face_part), list(index))
    sub = np.flatnonzero(with_piece)
    pairs = nearest_face_pairs(coarse.cage.vertices, np.asarray(coarse.cage.faces)[sub], points)
    owner = np.asarray(face_part)[sub][pairs[:, 0]]
    support = [points[np.unique(pairs[owner == piece.part, 1])] for piece in pieces]
    if cfg.parts.piece_planes is PiecePlanes.points:
        # the planes of each piece: the hull of its own points, facets merged within piece_angle
        # (a cavity this may leave inside is found by the probe's interior points)
        for piece, pts in zip(pieces, support):
            planes = support_planes(pts, angle) if len(pts) >= 4 else None
            if planes is not None:
                piece.normals, piece.base, piece.center = planes.normals, planes.offsets, planes.center
                piece.offsets = piece.base.copy()
    for piece, pts in zip(pieces, support):
        inflate_piece(piece, pts, margin, cfg.inward)
    if split_depth > 0 and cfg.parts.piece_planes is PiecePlanes.points:
        pieces = split_concave(pieces, cfg.split.concavity * inputs.diag, split_depth, angle, cfg.split.budget)
        for piece in pieces:
            inflate_piece(piece, piece.points, margin, cfg.inward)
    return pieces


def _build_once(inputs: InflationInputs, cfg: InflateConfig, simplify: float, split_depth: int) -> BuiltCage:
    """One parts pass with the weld simplified within ``simplify`` (absolute; 0 = not)."""
    margin = inputs.delta + simplify
    robust = cfg.parts.robust_hulls
    pieces = _supported_pieces(inputs, cfg, margin, split_depth)
    support = [piece.points for piece in pieces]
    solids: dict[int, CachedSolid] = {}  # the pieces' solids, reused by the welds while a piece is unchanged
    welded = unite_pieces(pieces, simplify, robust, solids)
    weld_simplify = simplify
    if simplify > 0 and len(cage_self_crossings(welded.vertices, welded.faces)):
        # manifold3d's simplification made the union cross itself: these pieces (inflated
        # with the simplification's margin too) are welded without it from here on
        weld_simplify = 0.0
        welded = unite_pieces(pieces, 0.0, robust, solids)
    history: list[RepairRound] = []
    rounds = 0
    for rounds in range(1, cfg.repair_budget + 1):
        found = inputs.probe.offenders(welded.vertices, welded.faces)
        history.append(RepairRound.of(found))
        if len(found.faces) == 0:
            rounds -= 1
            break
        owner = welded.face_piece[found.faces]
        touched = []
        for k in np.unique(owner[owner >= 0]).tolist():  # pieces: tens
            support[k] = np.concatenate([support[k], found.points[owner == k]])
            inflate_piece(pieces[k], support[k], margin, cfg.inward)
            touched.append(k)
        if not touched:
            break
        welded = unite_pieces(pieces, weld_simplify, robust, solids)
    facts = PartsFacts(tuple(history), len(pieces), weld_simplify if weld_simplify != simplify else None)
    cage = Cage(vertices=welded.vertices, faces=welded.faces, face_part=welded.face_part)
    return BuiltCage(tidy_cage(cage, cfg.clean.tidy_tolerance * inputs.diag), rounds, facts)
