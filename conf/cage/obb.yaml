# Baseline: oriented bounding box, offset outward by cage.offset x bbox diagonal
method: obb
offset: 0.005
