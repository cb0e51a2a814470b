# Joints from the radius-change heuristic along skeleton branches
method: radius
radius_change: 0.25
merge_distance: 0.03
