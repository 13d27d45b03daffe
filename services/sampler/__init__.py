"""Sampler: semantic waypoint selection (paper §III-A): utility U (eq. 1), distribution P (eq. 2), projection."""
