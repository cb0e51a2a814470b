"""Procedural articulated shapes with exact joint, skeleton and part labels.

``data_synth.character.tpose_character(seed)`` gives a T-pose humanoid;
``data_synth.families.make_shape(family, seed)`` any family; the dataset
writer and its CLI (``o3dcage-synth``) live in ``dataset`` and ``cli``.
"""
from .labels import SynthShape

__all__ = ["SynthShape"]
