# Detect a global reflection plane and symmetrise the sections (o3dcage/symmetry/detect.py)
mode: auto
tolerance: 0.02
samples: 4000
iterations: 12
# a mesh that is its own mirror image vertex for vertex (within this) gets a mirrored skeleton, joints, sections and coarse cage
exact_tolerance: 1.0e-06
