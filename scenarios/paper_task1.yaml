# Paper Task 1 (Section IV-A, Fig. 5): the Denso VS-6556 on a workbench reaches
# a target behind the upper hole of a partition plate 460 mm from its base.
name: paper_task1
description: >
  Approach a target 0.1 m behind the upper hole of a partition plate.
robot: denso_vs6556
# The paper does not give its start pose.  We start on the near side of the
# plate with the arm swung round to J1 = 120 deg (the DENSO home pose
# (0, 0, 90, 0, 90, 0) otherwise): from the home pose itself, facing the plate,
# the wrist is 55 mm from the plate above the hole and the method (with any
# beta we tried) runs the wrist into the plate or stalls there.
start_deg: [120, 0, 90, 0, 90, 0]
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
