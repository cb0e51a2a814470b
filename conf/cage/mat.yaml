# The medial-axis pipeline (sections, coarse cage, inflation)
method: mat
# coarse cage (o3dcage/coarse/build.py): 0 = flat leaf caps (the leaf quad closes its
# tube), > 0 = pyramid caps this multiple of the quad's smaller half-size high
cap_height: 0.0
# coplanar triangles of the welded cage merge within this distance (unit space; 0 = off)
merge_tolerance: 1.0e-4
