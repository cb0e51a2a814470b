"""Geometry shared by the stages: vectors, triangle distances and crossings, box pairs, cell
grids, plane slicing, convex hulls, ray and distance scenes, manifold3d conversions."""
