# Paper Task 1 (Section IV-A, Fig. 5): the Denso VS-6556 on a workbench reaches
# a target behind the upper hole of a partition plate 460 mm from its base.
name: paper_task1
description: >
  Approach a target 0.1 m behind the upper hole of a partition plate.
robot: denso_vs6556
# The paper does not give its start pose.  We start from the DENSO home pose
# (0, 0, 90, 0, 90, 0) deg, its most likely start: facing the plate, the
# flange at (0.37, 0, 0.615) m, the arm 55 mm from the plate.  From there the
# paper's method (`vf`, `paper` dynamics) reaches the target without a
# collision: 161 iterations, 419 mm, 9.2 mm minimum exact clearance.  This file
# used to start with the arm swung round to J1 = 120 deg because from home the
# method ran the wrist into the plate; that no longer holds for `vf`.  It still
# holds for two variants, measured: `--method vf-exact` runs the wrist (link5)
# into the plate at iteration 12 and `rigid_body` dynamics at iteration 22
# (both reach from J1 = 120 deg, where the tests run them).  The paper's
# 1525 mm of travel suggests that its start was farther from the target than
# the home pose is (231 mm in a straight line).
start_deg: [0, 0, 90, 0, 90, 0]
obstacles:
  - {name: bench, type: box, size: [1.2, 1.2, 0.05], position: [0.2, 0, -0.025]}
  - name: partition
    type: plate                # a box with rectangular through-holes
    size: [0.01, 0.9, 0.8]     # thickness (x), width (y), height (z) [m]
    position: [0.465, 0, 0.4]  # near face 460 mm from the base
    holes:
      - {center: [0, 0.10], size: [0.22, 0.22]}    # upper hole, z = 0.39..0.61
      - {center: [0, -0.20], size: [0.22, 0.22]}   # lower hole, z = 0.09..0.31
targets:
  - {position: [0.57, 0, 0.50], tolerance: 0.005}  # 0.1 m behind the upper hole
planner: {method: vf, max_iterations: 2000}
paper_reference: {iterations: 164, travel_distance_mm: 1525, compute_time_s: 16}
