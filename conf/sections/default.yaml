# Cross-sections at joint, branch and leaf nodes (sections.py)
min_spacing: 1.0
