# Cage inflation, the paper's Eq. 3-5 (o3dcage/inflate/driver.py); keep in sync with config.InflateConfig
delta: 0.002            # anchor offset Δd, fraction of the bbox diagonal (0 = tight)
lambda_normal: 0.1      # λ of Eq. 5 (normal term vs proximity term)
iterations: 5           # Eq. 3-5 passes per solve
repair_budget: 12       # local repair rounds after the iterations (per method)
plane_weight: 100.0     # weight of the soft plane rows in the least squares
inward: false           # faces starting outside their part may move in (paper: no)
update_normals: true    # each pass takes the faces' current normals
support: nearest        # part (paper's M') | nearest | nearest_part
methods: [mesh, split, parts, eq5, hull]   # tried in order until one verifies
compete: [hull]         # ... then these run too; the best verified cage wins
coarse_simplify: 0.003  # simplify the coarse cage first (fraction of the diagonal; 0 = off)
tie_tolerance: 0.001    # weld closer vertices; thinner faces get no plane
min_clearance: 0.0001   # clearance kept when a face gives up Δd to untangle
point_spacing: 0.01     # surface point spacing on long triangles
point_budget: 50000     # at most this many extra surface points
weld_simplify: 0.0005   # parts: simplification of the weld
piece_planes: points    # parts: planes of a piece from its points' hull (points) or the coarse piece (coarse)
piece_angle: 16.0       # parts: merge facet normals within this angle (degrees)
robust_hulls: false     # parts/split: piece hulls from qhull (a failing cage that crosses itself is retried so anyway)
split_concavity: 0.03   # split: split a piece whose hull strays this far (fraction of the diagonal) from its points
split_depth: 2          # split: at most this many recursive cuts
split_budget: null      # split: the most concave pieces first, at most this many cuts in all (null = no limit)
hull_angle: 8.0         # hull: merge facet normals within this angle (degrees)
tidy_tolerance: 1.0e-6  # degenerate output triangles are welded / flipped away
max_faces: 160          # verified cages with more faces are decimated (enclosing collapses) to this
decimate_max_cost: 0.003 # a collapse adds at most this fraction of the mesh volume
decimate_cap_growth: 2.0 # ... raised by this factor when the collapses stall above max_faces
decimate_cap_levels: 5  # ... at most this many times
decimate_lp_planes: 16  # cheapest collapses with stars of at most this many planes get the exact LP position
decimate_lp_faces: 4.0  # ... once the cage has at most this multiple of max_faces faces
decimate_rounds: 60     # at most this many rounds of collapses per decimation (a stalled one moves on to the next cap)
mesh_collapse: true     # a cage left above max_faces gets collapses tested against the mesh
mesh_collapse_level: 1  # ... from this cap level on, before the cap is raised
shrink_rounds: 1        # decimate-then-shrink rounds (capped collapses)
shrink_sweeps: 4        # shrink sweeps after every decimation (0 = off)
shrink_sweeps_between: 1 # ... only this many while the cage is still above max_faces
shrink_repairs: 2       # a leaking shrunk cage: vertices near the leak put back, at most this often
mesh_max_faces: 160     # mesh: only for meshes with at most this many faces
