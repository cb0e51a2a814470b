"""The ring test: does a cage have a ring of vertices around each section?

A section (a quad with centre c, unit normal n and radius r, the mean distance
of its corners from c) is *ringed* by a cage when

- at least ``min_vertices`` (3) cage vertices lie within ``slab`` (0.35) r of the
  section's plane and within ``reach`` (2.5) r of c, measured in the plane, and
- those vertices surround the axis: their largest angular gap around n is below
  ``max_gap_deg`` (180°).

A ringed section is where an animator can grab the part beyond it and bend the
cage there. The test is scale-free, so it holds in unit or input coordinates.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from o3dcage.records import Section


@dataclass(frozen=True, slots=True)
class RingRule:
    """The thresholds of the ring test, in multiples of the section's radius."""

    slab: float = 0.35
    reach: float = 2.5
    min_vertices: int = 3
    max_gap_deg: float = 180.0


@dataclass(frozen=True, eq=False, slots=True)
class RingCheck:
    """Which sections a cage rings.

    ringed: (s,) bool, one flag per section in the order given;
    vertices: (s,) int64, how many cage vertices lie in each section's ring zone.
    """

    ringed: np.ndarray
    vertices: np.ndarray

    @property
    def count(self) -> int:
        return int(len(self.ringed))

    @property
    def ringed_count(self) -> int:
        return int(np.count_nonzero(self.ringed))

    @property
    def fraction(self) -> float:
        """Ringed sections over all sections (1.0 when there are none)."""
        return self.ringed_count / self.count if self.count else 1.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "ringed": self.ringed_count,
            "count": self.count,
            "ringed_fraction": self.fraction,
            "unringed": [int(i) for i in np.flatnonzero(~self.ringed)],
        }


@dataclass(frozen=True, eq=False, slots=True)
class SectionFrame:
    """A section as the ring test sees it: centre (3,), unit normal (3,), radius."""

    center: np.ndarray
    normal: np.ndarray
    radius: float


def section_frame(section: Section) -> SectionFrame:
    """Centre = mean of the quad's corners, radius = their mean distance from it."""
    quad = np.asarray(section.quad, dtype=np.float64)
    center = quad.mean(axis=0)
    normal = np.asarray(section.normal, dtype=np.float64)
    normal = normal / np.linalg.norm(normal)
    radius = float(np.linalg.norm(quad - center, axis=1).mean())
    return SectionFrame(center=center, normal=normal, radius=radius)


def plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (3,) spanning the plane orthogonal to ``normal``."""
    helper = np.eye(3)[int(np.argmin(np.abs(normal)))]
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(normal, u)


def largest_angular_gap(radial: np.ndarray, normal: np.ndarray) -> float:
    """Largest gap (radians) between the directions of in-plane offsets (k, 3) around ``normal``.

    2π when fewer than one direction is defined (offsets on the axis have none).
    """
    length = np.linalg.norm(radial, axis=1)
    radial = radial[length > 1e-12 * max(float(length.max(initial=0.0)), 1e-300)]
    if len(radial) == 0:
        return 2.0 * np.pi
    u, v = plane_basis(normal)
    angles = np.sort(np.arctan2(radial @ v, radial @ u))
    gaps = np.diff(angles, append=angles[0] + 2.0 * np.pi)
    return float(gaps.max())


def ring_vertices(cage_vertices: np.ndarray, frame: SectionFrame, rule: RingRule) -> np.ndarray:
    """The cage vertices (k, 3) in the section's ring zone, as offsets from its centre."""
    offsets = np.asarray(cage_vertices, dtype=np.float64) - frame.center
    height = offsets @ frame.normal
    radial = offsets - np.outer(height, frame.normal)
    in_plane = np.linalg.norm(radial, axis=1)
    zone = (np.abs(height) <= rule.slab * frame.radius) & (in_plane <= rule.reach * frame.radius)
    return radial[zone]


def is_ringed(cage_vertices: np.ndarray, section: Section, rule: RingRule = RingRule()) -> bool:
    """The ring test of one section against a cage's vertices (c, 3) float64."""
    return bool(check_rings(cage_vertices, [section], rule).ringed[0])


def check_rings(cage_vertices: np.ndarray, sections: Sequence[Section], rule: RingRule = RingRule()) -> RingCheck:
    """The ring test of every section against a cage's vertices (c, 3) float64."""
    ringed = np.zeros(len(sections), dtype=bool)
    counts = np.zeros(len(sections), dtype=np.int64)
    for i, section in enumerate(sections):
        frame = section_frame(section)
        radial = ring_vertices(cage_vertices, frame, rule)
        counts[i] = len(radial)
        ringed[i] = len(radial) >= rule.min_vertices and (
            largest_angular_gap(radial, frame.normal) < np.deg2rad(rule.max_gap_deg)
        )
    return RingCheck(ringed=ringed, vertices=counts)
