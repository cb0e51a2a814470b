"""Stage 8: inflation of the coarse cage until it encloses the mesh, then enclosing decimation."""
