# Dense Poisson-disk surface sampling (sampling.py)
points: 50000
oversample: 4
