# Paper Task 2 (Section IV-B, Figs. 6-7) with a deep first target: as
# paper_task2.yaml, but the first target 0.1 m behind the lower hole
# (x = 0.57 m, the depth of Task 1's target; the paper gives no depth for
# Task 2's targets) instead of 20 mm behind the plate (x = 0.49 m).
#
# What happens here (measured, RRTConnect, seed 0):
# - `--method vf` (the paper's method) stalls: the forearm's D_min meets the
#   plate face above the lower hole and the arm stops with the flange at
#   (0.50, 0, 0.22), 75 mm short of the first target, after 645 iterations
#   and 1161 mm of travel, collision-free (1.2 mm minimum clearance).  Exit 1.
#   From the home pose it stops at the same place (74 mm short).
# - `--method hybrid` does not start: IK finds collision-free goal poses
#   (up to 32 mm clearance, every one with J2 near its 135 deg limit), but
#   RRTConnect finds no path to the one it picks in its 2 s (nor in 10 s,
#   nor with seeds 1 and 2, nor RRT; `--method ompl` not in 60 s).  Status
#   no_path, 0 iterations.  Exit 1.
# So this file does not succeed; it is here to show that depth honestly.
name: paper_task2_deep
description: >
  Paper Task 2 with the first target at Task 1's depth, 0.1 m behind the
  lower hole (the paper gives no depth for Task 2): the method stalls in front of it (a local minimum).
robot: denso_vs6556
start_deg: [120, 0, 90, 0, 90, 0]   # as Task 2 (see paper_task2.yaml)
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
  # 0.1 m behind the lower hole, as in the paper (see the top of this file).
  - {position: [0.57, 0, 0.20], tolerance: 0.005}
  # The hand-placed intermediate goal, in front of the bar between the holes.
  - {position: [0.35, 0, 0.40], tolerance: 0.02}
  # Behind the upper hole, as in Task 1.
  - {position: [0.57, 0, 0.50], tolerance: 0.005}
planner: {method: vf, max_iterations: 3000}
paper_reference: {iterations: 455, travel_distance_mm: 2220, compute_time_s: 43}
