"""Online path planning from the drone's camera (paper sec. 6): point cloud to growing B-spline."""
