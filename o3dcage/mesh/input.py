"""The input of a run, by ``input.mode``: a closed mesh, or a triangle soup and its closed proxy.

``closed``: :func:`~o3dcage.mesh.shape.make_shape` (one closed 2-manifold after
the safe repairs, or InvalidMeshError).  ``soup``: the triangles as they are
(:func:`~o3dcage.mesh.soup.make_soup`), and the pipeline's Shape is made of
their proxy (:func:`~o3dcage.mesh.proxy.build_proxy`).  ``auto``: ``closed``
when it succeeds; a :class:`~o3dcage.errors.NotClosedError` (open,
non-manifold, non-orientable, flat) makes it ``soup``, any other error stands.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from o3dcage.config import InputConfig, InputMode
from o3dcage.errors import NotClosedError
from o3dcage.mesh.io import read_mesh
from o3dcage.mesh.proxy import Proxy, build_proxy
from o3dcage.mesh.shape import make_shape
from o3dcage.mesh.soup import make_soup
from o3dcage.records import Normalization, Shape, Soup


@dataclass(frozen=True, eq=False, slots=True)
class LoadedInput:
    """shape: what the pipeline runs on (the validated mesh, or the soup's proxy); mode: ``closed``
    or ``soup``; soup and proxy: the input triangles and their proxy (None for a closed mesh)."""

    shape: Shape
    mode: InputMode
    soup: Soup | None = None
    proxy: Proxy | None = None

    def facts(self) -> dict[str, object]:
        """report.json ``input`` facts of the mode (input units)."""
        out: dict[str, object] = {"mode": self.mode.value}
        if self.soup is not None and self.proxy is not None:
            out["soup"] = {
                "vertices": int(len(self.soup.vertices)), "faces": int(len(self.soup.faces)),
                "dropped_faces": int(self.soup.dropped_faces), "not_closed": self.soup.reason,
                "bbox_diagonal": self.soup.bbox_diagonal,
            }
            out["proxy"] = self.proxy.facts.to_dict()
        return out


def load_input(path: str | os.PathLike[str], cfg: InputConfig | None = None) -> LoadedInput:
    """Read a mesh file and take it by ``cfg.mode`` (see :func:`load_arrays`)."""
    vertices, faces = read_mesh(path)
    return load_arrays(vertices, faces, cfg, name=Path(path).stem)


def load_arrays(vertices: np.ndarray, faces: np.ndarray, cfg: InputConfig | None = None,
                name: str = "shape") -> LoadedInput:
    """Raw arrays (vertices (n, 3) float, faces (m, 3) int, input coordinates) -> LoadedInput by mode."""
    cfg = cfg or InputConfig()
    mode = InputMode(cfg.mode)
    reason = "input.mode=soup"
    if mode != InputMode.soup:
        try:
            return LoadedInput(shape=make_shape(vertices, faces, cfg, name=name), mode=InputMode.closed)
        except NotClosedError as error:
            if mode == InputMode.closed:
                raise
            reason = error.message
    soup = make_soup(vertices, faces, name=name, reason=reason, degenerate_area=cfg.degenerate_area)
    proxy = build_proxy(soup, cfg.proxy)
    return LoadedInput(shape=proxy_shape(proxy, name), mode=InputMode.soup, soup=soup, proxy=proxy)


def proxy_shape(proxy: Proxy, name: str) -> Shape:
    """The Shape of a proxy, normalised as :func:`~o3dcage.mesh.shape.make_shape` normalises.

    No repair runs: manifold3d made the proxy a closed, oriented 2-manifold, and
    welding would merge the distinct vertices it keeps where two sheets touch.
    """
    v = proxy.vertices
    centre = 0.5 * (v.max(axis=0) + v.min(axis=0))
    normalization = Normalization(center=centre, scale=float(np.linalg.norm(v - centre, axis=1).max()))
    return Shape(vertices=normalization.to_unit(v), faces=proxy.faces, normalization=normalization, name=name)
