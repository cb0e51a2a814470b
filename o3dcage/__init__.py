"""o3dcage: automatic, verified, joint-aware coarse cages for closed triangle meshes.

Public API::

    import o3dcage
    result = o3dcage.generate_cage("mesh.obj", overrides=["cage=obb"])
    result.verification.ok, result.cage.vertices, result.cage.faces
    shape = o3dcage.load_mesh("mesh.obj")
    facts = o3dcage.verify_cage("mesh.obj", "cage.obj")
"""
from o3dcage.api import generate_cage, load_mesh, verify_cage
from o3dcage.config import compose
from o3dcage.errors import ConfigError, InvalidMeshError, O3dcageError, StageError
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
    Verification,
)

__version__ = "0.1.0"

__all__ = [
    "generate_cage",
    "load_mesh",
    "verify_cage",
    "compose",
    "O3dcageError",
    "InvalidMeshError",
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
    "Verification",
]
