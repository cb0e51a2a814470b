# Baseline: convex hull, offset outward by cage.offset x bbox diagonal
method: hull
offset: 0.005
