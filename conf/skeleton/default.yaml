# Curve skeleton from medial points (skeleton.py)
nodes: 400
prune_ratio: 1.5
