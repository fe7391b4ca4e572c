# Franka Emika Panda from the installed example-robot-data (no network).
# The seven arm joints are planned; the fingers are held fixed.
name: panda
urdf: example-robot-data:panda_description/urdf/panda.urdf
srdf: example-robot-data:panda_description/srdf/panda.srdf   # self-collision: its disabled pairs
end_effector_frame: panda_hand_tcp
vmax: 0.2
locked_joints: {panda_finger_joint1: 0.035, panda_finger_joint2: 0.035}
# No ellipsoids: vfplan fits one least-volume D_min per moving link from the
# collision meshes (vfplan_pin/covers.py; `vfplan covers panda` shows them).
# Franka's published joint limits.
acceleration_limits: [15, 7.5, 10, 12.5, 15, 20, 20]               # [rad/s^2]
jerk_limits: [7500, 3750, 5000, 6250, 7500, 10000, 10000]          # [rad/s^3]
allowed_contacts:
  - [panda_link0, bench]
