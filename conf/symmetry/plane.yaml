# Symmetrise the sections about an explicit plane [nx, ny, nz, d] (n.x = d, unit space);
# override it with e.g. `symmetry=plane symmetry.plane=[0,0,1,0]`
mode: plane
plane: [1.0, 0.0, 0.0, 0.0]
tolerance: 0.02
samples: 4000
iterations: 12
