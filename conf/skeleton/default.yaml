# Curve skeleton: geodesic level-set (Reeb) graph placed on the medial balls (skeleton.py)
band_width: 0.04
prune_ratio: 1.5
graph_points: 12000
neighbors: 10
link_factor: 3.0
max_clean_rounds: 8
radius_quantile: 0.3
