# Cross-sections at joint, leaf and branch nodes (o3dcage/sections/cut.py).
# Lengths are multiples of the local skeleton radius unless stated.
min_spacing: 1.0
junction_scale: 1.0
arm_ratio: 1.5
short_tube_length: 0.5
short_tube_fraction: 0.5
min_leaf_length: 0.0
bend_deviation: 1.0
bend_min_deviation: 0.05
max_faces: 150
leaf_drop_ratio: 12.0
joint_cover: 0.05
tangent_window: 1.0
max_loop_distance: 2.0
min_quad_half: 0.002
