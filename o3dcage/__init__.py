"""o3dcage: automatic, verified, joint-aware coarse cages for triangle meshes, closed or not.

Public API::

    import o3dcage
    result = o3dcage.generate_cage("mesh.obj", overrides=["cage=obb"])
    result.verification.ok, result.cage.vertices, result.cage.faces
    shape = o3dcage.load_mesh("mesh.obj")
    facts = o3dcage.verify_cage("mesh.obj", "cage.obj")
    taken = o3dcage.load_input("open.obj")  # closed, or a soup with its closed proxy
"""
from o3dcage.api import generate_cage, load_input, load_mesh, verify_cage
from o3dcage.config import compose
from o3dcage.errors import ConfigError, InvalidMeshError, NotClosedError, O3dcageError, StageError
from o3dcage.records import (
    Cage,
    CageResult,
    CoarseCage,
    Joints,
    MedialAxis,
    Normalization,
    Samples,
    Section,
    Shape,
    Skeleton,
    Soup,
    Verification,
)

__version__ = "0.1.0"

__all__ = [
    "generate_cage",
    "load_input",
    "load_mesh",
    "verify_cage",
    "compose",
    "O3dcageError",
    "InvalidMeshError",
    "NotClosedError",
    "ConfigError",
    "StageError",
    "Cage",
    "CageResult",
    "CoarseCage",
    "Joints",
    "MedialAxis",
    "Normalization",
    "Samples",
    "Section",
    "Shape",
    "Skeleton",
    "Soup",
    "Verification",
]
