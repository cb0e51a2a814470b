# Shrinking-ball medial axis (medial.py)
max_iterations: 30
min_separation_deg: 25.0
min_radius: 1.0e-4
fallback_radius: 2.0
