"""Stage 9: verification of a cage against the mesh it should enclose."""
