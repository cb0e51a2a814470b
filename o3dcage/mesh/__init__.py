"""Stage 1-2: reading, validating, repairing and normalising meshes; dense surface samples."""
