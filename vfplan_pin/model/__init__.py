"""Layer 1, the model: robots, obstacles, exact collision with Coal, IK, ellipsoid covers, joint paths."""
