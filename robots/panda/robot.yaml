# Franka Emika Panda from the installed example-robot-data (no network).
# The seven arm joints are planned; the fingers are held fixed.
name: panda
urdf: example-robot-data:panda_description/urdf/panda.urdf
end_effector_frame: panda_hand_tcp
vmax: 0.2
locked_joints: {panda_finger_joint1: 0.035, panda_finger_joint2: 0.035}
ellipsoids:
  - {name: upper_arm, frame: panda_link2, p1: [0, 0.08, 0], p2: [0, -0.40, 0], kp: 1.12}
  - {name: elbow, frame: panda_link4, p1: [0.06, -0.02, 0], p2: [-0.14, 0.14, 0], kp: 1.3}
  - {name: forearm, frame: panda_link5, p1: [0, 0, -0.32], p2: [0, 0, 0.10], kp: 1.12}
  - {name: hand, frame: panda_link7, p1: [0, 0, 0.0], p2: [0, 0, 0.25], kp: 1.25}
allowed_contacts:
  - [panda_link0, bench]
