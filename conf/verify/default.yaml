# Verification tolerances (verify.py)
volume_tolerance: 1.0e-6
distance_tolerance: 1.0e-5
self_intersection: true
