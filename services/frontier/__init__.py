"""Frontier baseline: nearest frontier on a 2-D traversability grid, as explore_lite does."""
