# The method on another arm (the paper: "any type of manipulators ... any
# DOFs"): the end-effector must get round a box pillar that stands across the
# straight line from its start to the target.
name: ur5_box
description: The UR5 gets round a box pillar that stands across the straight line from its start to the target.
robot: ur5
start: [0, -1.5708, 1.5708, -1.5708, -1.5708, 0]   # [rad]
obstacles:
  - {name: bench, type: box, size: [1.2, 1.2, 0.05], position: [0, 0, -0.025]}
  - {name: pillar, type: box, size: [0.15, 0.10, 0.40], position: [0.50, -0.10, 0.20]}
targets:
  - {position: [0.45, -0.35, 0.30], tolerance: 0.005}
allowed_contacts:
  - [base_link, bench]
planner: {method: vf, max_iterations: 2000}
