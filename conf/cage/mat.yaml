# The medial-axis pipeline (sections, coarse cage, inflation)
method: mat
