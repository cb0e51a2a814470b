# Dense Poisson-disk surface sampling (sampling.py)
points: 50000
oversample: 3
smooth_angle_deg: 30.0
