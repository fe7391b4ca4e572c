# Two UR5s on one bench, 0.9 m apart, reaching across a shared table to targets on each
# other's side: their straight paths cross above the table.  The safety layer keeps the arms
# apart (arm-to-arm dampers); with --arms-in-field each arm's links are also moving obstacles
# for the other arm's field (capsules along its ellipsoid covers).
name: dynamic_two_ur5
description: >
  Two UR5 arms (left at y = -0.45 m, right at y = +0.45 m, both facing +x) reach over a
  shared table to crossing targets: left to a point on the right's side, right to one on the
  left's side.  Run online with vfplan run (both arms stepped in the same control cycle,
  checked arm against arm, against the scene and for self-collision in space-time).
notes: >
  With vfplan run's defaults (the online profile) both arms reach and hold their goals, nothing
  touches: the arms are kept apart by the safety layer's arm-to-arm dampers (62-63 mm at the
  closest).  With each arm's covers also in the other's field (`--arms-in-field`, as before issue
  23) the left arm holds its goal in the right arm's way and pushes it off its own: the right arm
  stays about 63 mm short (README, "Moving obstacles and two arms").  With the paper profile,
  `vfplan run scenarios/dynamic_two_ur5.yaml --profile paper --time-scale 2 --duration 20`: both
  arms reach (about 8.6 s and 8.9 s) and hold their goals.  Earlier cuts of this scene (targets at
  the same x, left's at z = 0.30 above the table) left the arms blocking each other, or drove the
  left wrist into the table at time scale 5; the check reported it as a collision.
arms:
  - name: left
    robot: ur5
    base: {position: [0.0, -0.45, 0.0], orientation: [0, 0, 0, 1]}
    start: [0, -1.5708, 1.5708, -1.5708, -1.5708, 0]   # [rad]
    targets:
      - {position: [0.55, 0.15, 0.40], tolerance: 0.005}   # on the right arm's side (y > 0)
  - name: right
    robot: ur5
    base: {position: [0.0, 0.45, 0.0], orientation: [0, 0, 0, 1]}
    start: [0, -1.5708, 1.5708, -1.5708, -1.5708, 0]   # [rad]
    targets:
      - {position: [0.30, -0.15, 0.55], tolerance: 0.005}  # on the left arm's side (y < 0)
obstacles:
  - {name: bench, type: box, size: [1.2, 1.8, 0.05], position: [0, 0, -0.025]}
  - {name: table, type: box, size: [0.3, 0.6, 0.15], position: [0.55, 0, 0.075]}
allowed_contacts:
  - [base_link, bench]
planner: {method: vf, max_iterations: 2000}
