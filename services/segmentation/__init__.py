"""Segmentation: RGB -> per-pixel classes. ``oracle`` forwards the simulator's labels."""
