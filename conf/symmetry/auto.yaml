# Detect a global reflection plane and symmetrise the sections (o3dcage/symmetry.py)
mode: auto
tolerance: 0.02
samples: 4000
iterations: 12
