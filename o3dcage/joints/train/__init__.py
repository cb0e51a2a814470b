"""Training and evaluation data of the PointNet++ joint regressor (not used by a run)."""
