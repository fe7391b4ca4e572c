# A moving obstacle for the UR5 (based on scenarios/ur5_box.yaml: same robot, start, bench and
# target; the pillar is replaced by a pendulum): a bar hangs from a pivot above the table and
# swings twice, 45 deg each way, in the vertical plane y = -0.12 that the straight line from the
# start to the target crosses.  The arm must keep out of its way, then reach the goal.
name: dynamic_ur5_swing
description: >
  A 0.6 m bar swinging like a pendulum (pivot (0.47, -0.12, 0.95), +-45 deg, period 4 s)
  between the UR5's start and its target, twice; then it rests at its far extreme.  A moving
  scene: vfplan run executes it online (vfplan validate checks the start against the
  obstacles at t = 0; vfplan plan refuses it).
notes: >
  Until issue 23 the bar swung forever, and the goal itself lay in its sweep: the goal
  configuration nearest the start is hit by it (-78.5 mm at worst over a period), and of 40 IK
  solutions of the target only 3 keep clear of it all period, by at most 7.6 mm, so no arm could
  reach the goal and hold it (a shorter bar that leaves the goal clear no longer crosses the
  straight path).  Now it swings twice (8 s) and rests: the arm must keep out of its way, then
  reach the goal; the run lasts 15 s (online: below).  The swing is
  sampled at 16 waypoints per period, theta(t) = -45 deg cos(2 pi t / 4 s), with positions
  interpolated linearly and orientations slerped: the bar's top end stays within 4 mm of
  the pivot (3.4 mm at worst, between waypoints).
robot: ur5
start: [0, -1.5708, 1.5708, -1.5708, -1.5708, 0]   # [rad]
obstacles:
  - {name: bench, type: box, size: [1.2, 1.2, 0.05], position: [0, 0, -0.025]}
  - name: pendulum
    type: box
    size: [0.04, 0.04, 0.6]
    position: [0.47, -0.12, 0.65]   # hanging straight down from the pivot (0.47, -0.12, 0.95)
    motion:
      type: waypoints
      loop: false                   # two swings (8 s), then it rests where it started
      # theta = -45 deg cos(2 pi t / 4 s) about the world y axis, through the pivot; each
      # position is the centre's displacement from `position`, each orientation the rotation
      # R_y(theta) applied to the bar, as quaternions [x, y, z, w].  At t = 0 the bar is at its
      # far extreme, its lower end at (0.89, -0.12, 0.53), away from the arm.
      times: [0, 0.25, 0.5, 0.75, 1, 1.25, 1.5, 1.75, 2, 2.25, 2.5, 2.75, 3, 3.25, 3.5, 3.75, 4, 4.25, 4.5, 4.75, 5, 5.25, 5.5, 5.75, 6, 6.25, 6.5, 6.75, 7, 7.25, 7.5, 7.75, 8]
      positions:
        - [0.2121, 0.0, 0.0879]
        - [0.1991, 0.0, 0.0756]
        - [0.1582, 0.0, 0.0451]
        - [0.0888, 0.0, 0.0134]
        - [0.0, 0.0, 0.0]
        - [-0.0888, 0.0, 0.0134]
        - [-0.1582, 0.0, 0.0451]
        - [-0.1991, 0.0, 0.0756]
        - [-0.2121, 0.0, 0.0879]
        - [-0.1991, 0.0, 0.0756]
        - [-0.1582, 0.0, 0.0451]
        - [-0.0888, 0.0, 0.0134]
        - [0.0, 0.0, 0.0]
        - [0.0888, 0.0, 0.0134]
        - [0.1582, 0.0, 0.0451]
        - [0.1991, 0.0, 0.0756]
        - [0.2121, 0.0, 0.0879]
        - [0.1991, 0.0, 0.0756]
        - [0.1582, 0.0, 0.0451]
        - [0.0888, 0.0, 0.0134]
        - [0.0, 0.0, 0.0]
        - [-0.0888, 0.0, 0.0134]
        - [-0.1582, 0.0, 0.0451]
        - [-0.1991, 0.0, 0.0756]
        - [-0.2121, 0.0, 0.0879]
        - [-0.1991, 0.0, 0.0756]
        - [-0.1582, 0.0, 0.0451]
        - [-0.0888, 0.0, 0.0134]
        - [0.0, 0.0, 0.0]
        - [0.0888, 0.0, 0.0134]
        - [0.1582, 0.0, 0.0451]
        - [0.1991, 0.0, 0.0756]
        - [0.2121, 0.0, 0.0879]
      orientations:
        - [0.0, -0.3827, 0.0, 0.9239]
        - [0.0, -0.3549, 0.0, 0.9349]
        - [0.0, -0.2741, 0.0, 0.9617]
        - [0.0, -0.1497, 0.0, 0.9887]
        - [0.0, 0.0, 0.0, 1.0]
        - [0.0, 0.1497, 0.0, 0.9887]
        - [0.0, 0.2741, 0.0, 0.9617]
        - [0.0, 0.3549, 0.0, 0.9349]
        - [0.0, 0.3827, 0.0, 0.9239]
        - [0.0, 0.3549, 0.0, 0.9349]
        - [0.0, 0.2741, 0.0, 0.9617]
        - [0.0, 0.1497, 0.0, 0.9887]
        - [0.0, 0.0, 0.0, 1.0]
        - [0.0, -0.1497, 0.0, 0.9887]
        - [0.0, -0.2741, 0.0, 0.9617]
        - [0.0, -0.3549, 0.0, 0.9349]
        - [0.0, -0.3827, 0.0, 0.9239]
        - [0.0, -0.3549, 0.0, 0.9349]
        - [0.0, -0.2741, 0.0, 0.9617]
        - [0.0, -0.1497, 0.0, 0.9887]
        - [0.0, 0.0, 0.0, 1.0]
        - [0.0, 0.1497, 0.0, 0.9887]
        - [0.0, 0.2741, 0.0, 0.9617]
        - [0.0, 0.3549, 0.0, 0.9349]
        - [0.0, 0.3827, 0.0, 0.9239]
        - [0.0, 0.3549, 0.0, 0.9349]
        - [0.0, 0.2741, 0.0, 0.9617]
        - [0.0, 0.1497, 0.0, 0.9887]
        - [0.0, 0.0, 0.0, 1.0]
        - [0.0, -0.1497, 0.0, 0.9887]
        - [0.0, -0.2741, 0.0, 0.9617]
        - [0.0, -0.3549, 0.0, 0.9349]
        - [0.0, -0.3827, 0.0, 0.9239]
targets:
  - {position: [0.45, -0.35, 0.30], tolerance: 0.005}
allowed_contacts:
  - [base_link, bench]
planner: {method: vf, max_iterations: 2000}
online: {duration_s: 15.0}   # the bar swings until 8 s; then the arm comes back and holds the goal
