"""Stage 3: the shrinking-ball medial axis of the surface samples."""
