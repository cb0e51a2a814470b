"""Stage 7: the coarse cage of tubes, junctions and caps; the sections-to-coarse-cage step."""
