"""Validator: boundary, traversability (LiDAR height grid), taboo-sphere and explored-voxel checks."""
