# Paper Task 2 without its hand-placed intermediate goal: behind the lower
# hole, then straight on to behind the upper hole.  The paper: "the virtual
# force based approach is a local method ... In task 2, the manipulator still
# needs a pre-planned intermediate goal."  `--method hybrid` finds its own.
name: paper_task2_unseeded
description: >
  Reach behind the lower hole, then behind the upper hole, with no hand-placed
  intermediate goal.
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
  # Behind the lower hole, but 20 mm behind the plate's back face (x = 0.47),
  # not 0.1 m (x = 0.57, Task 1's depth; the paper gives none for Task 2).  Aimed at x = 0.57 the
  # method stalls: the J2 axis is 0.335 m high, so to reach down to z = 0.2
  # the forearm slopes steeply down to the hole and its D_min meets the plate
  # face above it; the arm stops with the flange at (0.50, 0, 0.22), 75 mm
  # short.  The target is not out of reach: IK finds collision-free poses
  # with the flange at (0.57, 0, 0.20), up to 32 mm from everything, so the
  # stall is a local minimum of the method.  Every such pose we found has J2
  # near its 135 deg limit, far from where the method takes the arm, and
  # `hybrid` finds no path to one either (paper_task2_deep.yaml keeps
  # that depth and says what each method does there).
  # The shallower target of paper_task2.yaml, so that the two files differ
  # only in the missing intermediate goal.
  - {position: [0.49, 0, 0.20], tolerance: 0.005}
  # Behind the upper hole, as in Task 1.
  - {position: [0.57, 0, 0.50], tolerance: 0.005}
planner: {method: vf, max_iterations: 3000}
