# Curve skeleton: geodesic level-set (Reeb) graph placed on the medial balls (skeleton.py)
band_width: 0.04
prune_ratio: 1.5
max_refined_faces: 400000
max_clean_rounds: 6
