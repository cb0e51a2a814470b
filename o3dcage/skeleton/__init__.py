"""Stage 4: the curve skeleton on the medial balls, its branch paths and its quality metrics."""
