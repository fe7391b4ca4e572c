<?xml version="1.0"?>
<!--
  DENSO VS-6556 6-axis arm, simplified model built from primitives only.

  Kinematics (exact, from the public DENSO VS-6556 kinematics):
    J2 axis 0.335 above the mounting face, 0.075 in +x from the J1 axis;
    upper arm J2->J3 0.270; elbow offset 0.090; forearm J3->J5 0.295;
    J5 -> flange 0.080.
  Frame convention (DENSO): base_link origin = mounting face, z up.
    q = 0: arm points straight up, flange at (-0.015, 0, 0.980).
    q = (0, 0, 90, 0, 90, 0) deg: flange at (0.370, 0, 0.615), flange z = world -z.
  Joint limits and max speeds: public DENSO VS-6556 specification.

  APPROXIMATE / PLACEHOLDER values:
    - link masses: approximate values from the only public source known
      (link1 7.6, link2 2.8, link3 7.0, link4 2.9, link5 0.94, link6 0.3 kg);
      base_link 10 kg is a guess.
    - inertias: diagonal, from a solid box/cylinder of that mass and of the
      size of the main collision shape; centres of mass roughly mid-geometry.
    - joint efforts: placeholders (not from DENSO).
    - collision/visual shapes: hand-sized primitives, not CAD.
-->
<robot name="denso_vs6556">

  <material name="denso_white">
    <color rgba="0.9 0.9 0.88 1"/>
  </material>
  <material name="denso_dark_grey">
    <color rgba="0.3 0.3 0.32 1"/>
  </material>

  <!-- ===================== base_link (fixed, on the bench) ===================== -->
  <link name="base_link">
    <!-- mass is a guess -->
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.028583" ixy="0" ixz="0" iyy="0.028583" iyz="0" izz="0.0405"/>
    </inertial>
    <visual name="base_link_visual">
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.10"/></geometry>
      <material name="denso_dark_grey"/>
    </visual>
    <collision name="base_link_collision">
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.10"/></geometry>
    </collision>
  </link>

  <!-- ===================== link1: J1 column + shoulder ===================== -->
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- +-170 deg, 262.5 deg/s; effort is a placeholder -->
    <limit lower="-2.967060" upper="2.967060" velocity="4.581489" effort="100"/>
  </joint>

  <link name="link1">
    <!-- approx. mass 7.6 kg; inertia of a solid cylinder r 0.08, h 0.29 -->
    <inertial>
      <origin xyz="0.02 0 0.245" rpy="0 0 0"/>
      <mass value="7.6"/>
      <inertia ixx="0.065423" ixy="0" ixz="0" iyy="0.065423" iyz="0" izz="0.02432"/>
    </inertial>
    <visual name="link1_column_visual">
      <origin xyz="0 0 0.20" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.20"/></geometry>
      <material name="denso_white"/>
    </visual>
    <visual name="link1_shoulder_visual">
      <origin xyz="0.04 0 0.335" rpy="0 0 0"/>
      <geometry><box size="0.18 0.16 0.11"/></geometry>
      <material name="denso_white"/>
    </visual>
    <collision name="link1_column_collision">
      <origin xyz="0 0 0.20" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.20"/></geometry>
    </collision>
    <collision name="link1_shoulder_collision">
      <origin xyz="0.04 0 0.335" rpy="0 0 0"/>
      <geometry><box size="0.18 0.16 0.11"/></geometry>
    </collision>
  </link>

  <!-- ===================== link2: upper arm ===================== -->
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.075 0 0.335" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <!-- -100..+135 deg, 240 deg/s; effort is a placeholder -->
    <limit lower="-1.745329" upper="2.356194" velocity="4.188790" effort="100"/>
  </joint>

  <link name="link2">
    <!-- approx. mass 2.8 kg; inertia of a solid box 0.08 x 0.10 x 0.27 -->
    <inertial>
      <origin xyz="0 0 0.135" rpy="0 0 0"/>
      <mass value="2.8"/>
      <inertia ixx="0.019343" ixy="0" ixz="0" iyy="0.018503" iyz="0" izz="0.003827"/>
    </inertial>
    <visual name="link2_arm_visual">
      <origin xyz="0 0 0.135" rpy="0 0 0"/>
      <geometry><box size="0.08 0.10 0.27"/></geometry>
      <material name="denso_white"/>
    </visual>
    <visual name="link2_shoulder_visual">
      <!-- cylinder along y (the J2 axis) -->
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.055" length="0.12"/></geometry>
      <material name="denso_white"/>
    </visual>
    <collision name="link2_arm_collision">
      <origin xyz="0 0 0.135" rpy="0 0 0"/>
      <geometry><box size="0.08 0.10 0.27"/></geometry>
    </collision>
    <collision name="link2_shoulder_collision">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.055" length="0.12"/></geometry>
    </collision>
  </link>

  <!-- ===================== link3: elbow housing ===================== -->
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.270" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <!-- -119..+166 deg, 300 deg/s; effort is a placeholder -->
    <limit lower="-2.076942" upper="2.897247" velocity="5.235988" effort="60"/>
  </joint>

  <link name="link3">
    <!-- approx. mass 7.0 kg; inertia of a solid box 0.16 x 0.10 x 0.16 -->
    <inertial>
      <origin xyz="-0.045 0 0.04" rpy="0 0 0"/>
      <mass value="7.0"/>
      <inertia ixx="0.020767" ixy="0" ixz="0" iyy="0.029867" iyz="0" izz="0.020767"/>
    </inertial>
    <visual name="link3_elbow_visual">
      <origin xyz="-0.045 0 0.04" rpy="0 0 0"/>
      <geometry><box size="0.16 0.10 0.16"/></geometry>
      <material name="denso_white"/>
    </visual>
    <collision name="link3_elbow_collision">
      <origin xyz="-0.045 0 0.04" rpy="0 0 0"/>
      <geometry><box size="0.16 0.10 0.16"/></geometry>
    </collision>
  </link>

  <!-- ===================== link4: rotating forearm ===================== -->
  <!-- J4 axis parallel to the forearm, offset -0.090 in x from J3 (elbow offset) -->
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="-0.090 0 0.120" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- +-190 deg, 300 deg/s; effort is a placeholder -->
    <limit lower="-3.316126" upper="3.316126" velocity="5.235988" effort="20"/>
  </joint>

  <link name="link4">
    <!-- approx. mass 2.9 kg; inertia of a solid cylinder r 0.04, h 0.15 -->
    <inertial>
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <mass value="2.9"/>
      <inertia ixx="0.006597" ixy="0" ixz="0" iyy="0.006597" iyz="0" izz="0.00232"/>
    </inertial>
    <!-- forearm tube from 0.12 to 0.27 above J3 level -->
    <visual name="link4_forearm_visual">
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.15"/></geometry>
      <material name="denso_white"/>
    </visual>
    <collision name="link4_forearm_collision">
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.15"/></geometry>
    </collision>
  </link>

  <!-- ===================== link5: wrist ===================== -->
  <!-- J5 axis 0.295 above J3 along the forearm (0.120 + 0.175) -->
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.175" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <!-- +-120 deg, 300 deg/s; effort is a placeholder -->
    <limit lower="-2.094395" upper="2.094395" velocity="5.235988" effort="20"/>
  </joint>

  <link name="link5">
    <!-- approx. mass 0.94 kg; inertia of a solid cylinder r 0.035, l 0.08 along y -->
    <inertial>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <mass value="0.94"/>
      <inertia ixx="0.000789" ixy="0" ixz="0" iyy="0.000576" iyz="0" izz="0.000789"/>
    </inertial>
    <visual name="link5_wrist_visual">
      <!-- cylinder along y (the J5 axis), centred on the wrist centre -->
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.035" length="0.08"/></geometry>
      <material name="denso_white"/>
    </visual>
    <visual name="link5_neck_visual">
      <!-- J6 housing between the wrist centre and the flange disc -->
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.07"/></geometry>
      <material name="denso_white"/>
    </visual>
    <collision name="link5_wrist_collision">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.035" length="0.08"/></geometry>
    </collision>
    <collision name="link5_neck_collision">
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.07"/></geometry>
    </collision>
  </link>

  <!-- ===================== link6: flange disc ===================== -->
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0.070" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- +-360 deg, 480 deg/s; effort is a placeholder -->
    <limit lower="-6.283185" upper="6.283185" velocity="8.377580" effort="10"/>
  </joint>

  <link name="link6">
    <!-- approx. mass 0.3 kg; inertia of a solid disc r 0.03, t 0.01 -->
    <inertial>
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.00007" ixy="0" ixz="0" iyy="0.00007" iyz="0" izz="0.000135"/>
    </inertial>
    <visual name="link6_flange_visual">
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.01"/></geometry>
      <material name="denso_dark_grey"/>
    </visual>
    <collision name="link6_flange_collision">
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.01"/></geometry>
    </collision>
  </link>

  <!-- ===================== flange frame (tool mounting face) ===================== -->
  <!-- 0.080 from the J5 axis along the flange axis (0.070 + 0.010) -->
  <joint name="flange_joint" type="fixed">
    <parent link="link6"/>
    <child link="flange"/>
    <origin xyz="0 0 0.010" rpy="0 0 0"/>
  </joint>

  <link name="flange"/>

</robot>
