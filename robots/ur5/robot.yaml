# Universal Robots UR5 from the installed example-robot-data (no network).
name: ur5
urdf: example-robot-data:ur_description/urdf/ur5_robot.urdf
end_effector_frame: tool0
vmax: 0.2
# No ellipsoids: vfplan fits one least-volume D_min per moving link from the
# collision meshes (vfplan_pin/covers.py; `vfplan covers ur5` shows them).
allowed_contacts:
  - [base_link, bench]
