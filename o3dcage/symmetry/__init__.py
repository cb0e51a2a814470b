"""Stage 6 (with the sections): reflection symmetry, symmetric sections and exact mirror images."""
