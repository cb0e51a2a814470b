# PointNet++ joint regressor on the medial balls, shipped weights (o3dcage/joints/weights/)
method: pointnet2
# null = the shipped weights; threshold / nms_distance null = the values chosen in training
weights: null
threshold: null
nms_distance: null
# load the regressor in a helper process while sampling and the medial axis run (same joints):
# null = when a core is free (1-minute load average < cores - 0.25), true = always, false = never
helper: null
merge_distance: 0.03
# joints within pull_distance of the skeleton keep their position (the skeleton bends through
# them) when the bent edges stay inside the shape up to pull_tolerance; farther ones are projected
pull_distance: 0.3
pull_tolerance: 0.02
