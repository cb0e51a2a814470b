# Joints from the paper's radius-change rule along skeleton branches (the baseline)
method: radius
radius_change: 0.25
radius_window: 2.0
radius_end_margin: 1.0
merge_distance: 0.03
