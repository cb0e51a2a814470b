"""Shapes and helpers shared by the tests and the benchmark scripts (not used by a run)."""
