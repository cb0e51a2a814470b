# Cage inflation, the paper's Eq. 3-5 (o3dcage/inflate/driver.py). Typed by o3dcage.config.InflateConfig;
# tests/test_config_api.py checks that every value here is the schema's default.
delta: 0.002            # anchor offset Δd, fraction of the bbox diagonal (0 = tight)
methods: [mesh, split, parts, eq5, hull]   # tried in order until one verifies
compete: [hull]         # ... then these run too; the best verified cage wins
max_faces: 160          # verified cages with more faces are decimated (enclosing collapses) to this
repair_budget: 12       # local repair rounds after the solve (eq5) or the weld (parts, split)
inward: false           # faces / piece planes starting outside their part may move in (paper: no)
min_clearance: 0.0001   # clearance kept when a face gives up Δd to untangle
points:                 # the mesh points that bound the cage faces
  spacing: 0.01         # surface point spacing on long triangles (fraction of the diagonal)
  budget: 50000         # at most this many extra surface points
clean:
  coarse_simplify: 0.003  # simplify the coarse cage first (fraction of the diagonal; 0 = off)
  tie_tolerance: 0.001    # weld closer vertices; thinner faces get no plane
  tidy_tolerance: 1.0e-6  # degenerate output triangles are welded / flipped away
eq5:                    # method eq5: the paper's solve on the coarse cage's faces
  lambda_normal: 0.1    # λ of Eq. 5 (normal term vs proximity term)
  iterations: 5         # Eq. 3-5 passes per solve
  plane_weight: 100.0   # weight of the soft plane rows in the least squares
  update_normals: true  # each pass takes the faces' current normals
  support: nearest      # part (paper's M') | nearest | nearest_part
parts:                  # methods parts and split: convex pieces re-welded by a union
  piece_planes: points  # planes of a piece from its points' hull (points) or the coarse piece (coarse)
  piece_angle: 16.0     # merge facet normals within this angle (degrees)
  robust_hulls: false   # piece hulls from qhull (a failing cage that crosses itself is retried so anyway)
  weld_simplify: 0.0005 # simplification of the weld (fraction of the diagonal)
split:                  # method split: concave pieces cut first
  concavity: 0.03       # split a piece whose hull strays this far (fraction of the diagonal) from its points
  depth: 2              # at most this many recursive cuts
  budget: null          # the most concave pieces first, at most this many cuts in all (null = no limit)
hull:                   # method hull: one coarse convex hull
  angle: 8.0            # merge facet normals within this angle (degrees)
mesh:                   # method mesh: the mesh itself pushed out by Δd
  max_faces: 160        # only for meshes with at most this many faces
decimate:
  max_cost: 0.003       # a collapse adds at most this fraction of the mesh volume
  cap_growth: 2.0       # ... raised by this factor when the collapses stall above max_faces
  cap_levels: 5         # ... at most this many times
  lp_planes: 16         # cheapest collapses with stars of at most this many planes get the exact LP position
  lp_faces: 4.0         # ... once the cage has at most this multiple of max_faces faces
  rounds: 60            # at most this many rounds of collapses per decimation (a stalled one moves on)
  uncapped_last: true   # still above max_faces after the last level (no ring left to give up): no cap
mesh_collapse:
  enabled: true         # a cage left above max_faces gets collapses tested against the mesh
  level: 1              # ... from this cap level on, before the cap is raised
shrink:
  repairs: 2            # a leaking shrunk cage: vertices near the leak put back, at most this often
  rounds: 1             # decimate-then-shrink rounds per cap level
  sweeps: 4             # shrink sweeps after every decimation (0 = off)
  sweeps_between: 1     # ... only this many while the cage is still above max_faces
  soup_sweeps: 8        # a soup's cage: sweeps toward the input triangles after its proxy's cage (0 = off)
rings:                  # rings of cage vertices at the sections (o3dcage/inflate/ring_guard.py)
  keep: true            # cut the built cage at the section planes; decimation and shrink keep the rings
  vertices_per_ring: 4.0  # what one ring costs: the guarded sections are thinned to what max_faces holds
  min_vertices: 3       # the ring kept: at least this many vertices ...
  slab: 0.3             # ... within this multiple of the section radius of its plane,
  reach: 2.3            # ... and this multiple of it from its centre (in the plane),
  max_gap_deg: 170.0    # ... leaving no angular gap this wide around the axis
  release_level: 3      # from this cap level on, a stalled ladder gives up rings before raising the cap
  release_share: 1.0    # ... this share of the rings the faces above max_faces would hold, at a time
