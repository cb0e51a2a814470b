# Cage inflation, the paper's Eq. 3-5 (inflate.py)
delta: 0.01
lambda_normal: 0.1
iterations: 5
repair_budget: 20
