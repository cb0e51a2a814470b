# PointNet++ joint regressor on the medial balls, shipped weights (o3dcage/joints/weights/)
method: pointnet2
# null = the shipped weights; threshold / nms_distance null = the values chosen in training
weights: null
threshold: null
nms_distance: null
merge_distance: 0.03
