# Green coordinates (o3dcage/deform/green.py): conformal and shape-preserving; the mesh must lie inside the cage
method: green
