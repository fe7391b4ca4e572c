"""The virtual forces of the paper, as joint torques.

The attraction (eqs 1-4), the 3D-F2 ellipsoid field (eqs 10-14, 24), the exact-distance baseline
field, and their torques through the Jacobians (eqs 17-21).
"""
