# A moving obstacle for the UR5 (based on scenarios/ur5_box.yaml: same robot, start, bench and
# target; the pillar is replaced by a pendulum): a bar hangs from a pivot above the table and
# swings, 45 deg each way, in the vertical plane y = -0.12 that the straight line from the
# start to the target crosses.  The arm must pass the bar between swings, or under it.
name: dynamic_ur5_swing
description: >
  A 0.4 m bar swinging like a pendulum (pivot (0.47, -0.12, 0.95), +-45 deg, period 4 s)
  between the UR5's start and its target.  A moving scene: vfplan run executes it online
  (vfplan validate checks the start against the obstacles at t = 0; vfplan plan refuses it).
notes: >
  The bar was 0.6 m long until issue 23; it swept the goal itself: the IK solution nearest the
  start was hit by it (-78.5 mm at worst over a period), and of 40 IK solutions of the target only
  3 kept clear of it all period, by at most 7.6 mm (no arm could reach and hold the goal).  At
  0.4 m the goal configuration nearest the start keeps 101.6 mm from it; the bar still crosses
  the arm's way (its elbow and wrist pass under it).  The swing is
  sampled at 16 waypoints per period, theta(t) = -45 deg cos(2 pi t / 4 s), with positions
  interpolated linearly and orientations slerped: the bar's top end stays within 3 mm of
  the pivot (2.3 mm at worst, between waypoints).
robot: ur5
start: [0, -1.5708, 1.5708, -1.5708, -1.5708, 0]   # [rad]
obstacles:
  - {name: bench, type: box, size: [1.2, 1.2, 0.05], position: [0, 0, -0.025]}
  - name: pendulum
    type: box
    size: [0.04, 0.04, 0.4]
    position: [0.47, -0.12, 0.75]   # hanging straight down from the pivot (0.47, -0.12, 0.95)
    motion:
      type: waypoints
      loop: true                    # the last waypoint is the first: it swings forever
      # theta = -45 deg cos(2 pi t / 4 s) about the world y axis, through the pivot; each
      # position is the centre's displacement from `position`, each orientation the rotation
      # R_y(theta) applied to the bar, as quaternions [x, y, z, w].  At t = 0 the bar is at its
      # far extreme, its lower end at (0.75, -0.12, 0.67), away from the arm.
      times: [0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5, 2.75, 3.0, 3.25, 3.5, 3.75, 4.0]
      positions:
        - [0.1414, 0.0, 0.0586]
        - [0.1327, 0.0, 0.0504]
        - [0.1055, 0.0, 0.0301]
        - [0.0592, 0.0, 0.0089]
        - [0.0000, 0.0, 0.0000]
        - [-0.0592, 0.0, 0.0089]
        - [-0.1055, 0.0, 0.0301]
        - [-0.1327, 0.0, 0.0504]
        - [-0.1414, 0.0, 0.0586]
        - [-0.1327, 0.0, 0.0504]
        - [-0.1055, 0.0, 0.0301]
        - [-0.0592, 0.0, 0.0089]
        - [0.0000, 0.0, 0.0000]
        - [0.0592, 0.0, 0.0089]
        - [0.1055, 0.0, 0.0301]
        - [0.1327, 0.0, 0.0504]
        - [0.1414, 0.0, 0.0586]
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
targets:
  - {position: [0.45, -0.35, 0.30], tolerance: 0.005}
allowed_contacts:
  - [base_link, bench]
planner: {method: vf, max_iterations: 2000}
