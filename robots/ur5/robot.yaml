# Universal Robots UR5 from the installed example-robot-data (no network).
name: ur5
urdf: example-robot-data:ur_description/urdf/ur5_robot.urdf
end_effector_frame: tool0
vmax: 0.2
# Hand-placed covers along each link's main axis, sized from the collision
# meshes' bounds in the link frames.
ellipsoids:
  - {name: upper_arm, frame: upper_arm_link, p1: [0, 0, -0.10], p2: [0, 0, 0.525], kp: 1.06}
  - {name: forearm, frame: forearm_link, p1: [0, 0, -0.09], p2: [0, 0, 0.46], kp: 1.07}
  - {name: wrist, frame: wrist_2_link, p1: [0, -0.09, 0.09], p2: [0, 0.19, 0.09], kp: 1.2}
allowed_contacts:
  - [base_link, bench]
