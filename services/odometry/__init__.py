"""Odometry: pose and world-frame (registered) scans from LiDAR; ``ground_truth`` source for benchmarks."""
