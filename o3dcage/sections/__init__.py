"""Stage 6: cutting planes and quad cross-sections at joints, branches and leaves."""
