"""LiDAR odometry tools: evaluation against ground truth."""
