# Shrinking-ball medial axis (medial.py)
method: tree
tolerance: 0.005
min_separation_deg: 25.0
min_radius: 1.0e-4
min_radius_spacing: 0.5
ray_offset: 1.0e-6
leaf_size: 8
seed_leaves_log2: 2
max_iterations: 30
workers: 2
