# Universal Robots UR5 from the installed example-robot-data (no network).
name: ur5
urdf: example-robot-data:ur_description/urdf/ur5_robot.urdf
srdf: example-robot-data:ur_description/srdf/ur5.srdf        # self-collision: its disabled pairs
end_effector_frame: tool0
vmax: 0.2
# No ellipsoids: vfplan fits one least-volume D_min per moving link from the
# collision meshes (vfplan_pin/covers.py; `vfplan covers ur5` shows them).
# UR publishes no joint acceleration or jerk limits (the arm is torque
# limited).  5 rad/s^2 is the conservative value of UR's own MoveIt
# configuration; jerk = a / 0.05 s (vfplan_pin/timing.py's ramp rule).
acceleration_limits: [5.0, 5.0, 5.0, 5.0, 5.0, 5.0]               # [rad/s^2]
jerk_limits: [100.0, 100.0, 100.0, 100.0, 100.0, 100.0]            # [rad/s^3]
allowed_contacts:
  - [base_link, bench]
