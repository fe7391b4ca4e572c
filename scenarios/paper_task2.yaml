# Paper Task 2 (Section IV-B, Figs. 6-7): behind the lower hole, back out
# through the paper's hand-placed intermediate goal, then behind the upper hole.
name: paper_task2
description: >
  Reach behind the lower hole, withdraw through a hand-placed intermediate goal
  in front of the plate, then reach behind the upper hole.
robot: denso_vs6556
start_deg: [120, 0, 90, 0, 90, 0]   # as Task 1 (see paper_task1.yaml)
obstacles:
  - {name: bench, type: box, size: [1.2, 1.2, 0.05], position: [0.2, 0, -0.025]}
  - name: partition
    type: plate
    size: [0.01, 0.9, 0.8]
    position: [0.465, 0, 0.4]
    holes:
      - {center: [0, 0.10], size: [0.22, 0.22]}    # upper hole, z = 0.39..0.61
      - {center: [0, -0.20], size: [0.22, 0.22]}   # lower hole, z = 0.09..0.31
targets:
  # Behind the lower hole.  We first tried 0.1 m behind the plate (x = 0.57),
  # as in Task 1: the J2 axis is 0.335 m high, so to reach down to z = 0.2 the
  # forearm hangs nearly vertical and its D_min meets the plate face above the
  # hole; from every start we tried the arm stalled with the flange at
  # behind the plate's back face (x = 0.47), the least change that is reached.
  - {position: [0.49, 0, 0.20], tolerance: 0.005}
  # The hand-placed intermediate goal, in front of the bar between the holes.
  - {position: [0.35, 0, 0.40], tolerance: 0.02}
  # Behind the upper hole, as in Task 1.
  - {position: [0.57, 0, 0.50], tolerance: 0.005}
planner: {method: vf, max_iterations: 3000}
paper_reference: {iterations: 455, travel_distance_mm: 2220, compute_time_s: 43}
