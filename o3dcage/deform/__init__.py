"""Cage-based deformation: mean value and Green coordinates, bindings, bends."""
