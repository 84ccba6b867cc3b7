<?xml version="1.0"?>
<!--
  KUKA LBR iiwa 14 R820, written for this project from KUKA's published data (not derived from
  another URDF). Every link frame is parallel to the base frame at q = 0 (arm straight up).

  Sources:
  - Kinematics, axis ranges, axis speeds, axis torques: KUKA, "LBR iiwa 7 R800, LBR iiwa 14 R820
    Specifications" (Spez LBR iiwa, V5) and the KUKA LBR iiwa brochure ("Axis data" table):
      base to A2 axis 0.36 m, A2 to A4 0.42 m, A4 to A6 0.40 m, A6 to flange 0.126 m; all axes
      intersect the vertical line at q = 0 (no lateral offsets);
      ranges A1..A7 ±170, ±120, ±170, ±120, ±170, ±120, ±175 deg;
      speeds 85, 85, 100, 75, 130, 135, 135 deg/s; torques 320, 320, 176, 176, 110, 40, 40 N·m.
    The split of 0.36 m into 0.1575 + 0.2025 (A1 height inside the base), 0.42 into 0.2045 +
    0.2155, 0.40 into 0.1845 + 0.2155 and 0.126 into 0.081 + 0.045 only places link frames on the
    axis line; it does not affect forward kinematics.
  - Axis directions (A1 z, A2 +y, A3 z, A4 -y, A5 z, A6 +y, A7 z at q = 0) follow KUKA's positive
    rotation sense as used by the lbr_fri_ros2_stack description (lbr-stack, Apache-2.0).
  - Masses: total 29.9 kg (KUKA specification "weight approx. 29.9 kg"), split over the links as
    7.05, 5.29, 5.69, 3.46, 4.12, 1.56, 2.46, 0.27 kg (rounded per-link masses published in the
    lbr_fri_ros2_stack iiwa14 description, extracted there from KUKA CAD data).
  - Centres of mass and inertias are NOT published by KUKA: each link is modelled here as a solid
    cylinder (radius 0.05 to 0.09 m) between its joint and the next, centre of mass at mid-length.
    Good enough for gravity-torque estimates; not an identified dynamic model.

  Frames added for the cell:
  - iiwa_flange: the media flange mounting face (0.126 m above A6), z out of the flange.
  - tcp_screwdriver: OnRobot Screwdriver bit tip, nominal 0.30 m along the flange z axis.
  - tcp_gripper: Robotiq Hand-E fingertip centre, nominal 0.16 m along the flange z axis (Hand-E
    with its coupling).
  The tool offsets are nominal: measure them on the cell and override them under "tools:" in
  config/cell_geometry.yaml. Tool masses are not modelled (the tools are exchanged).
-->
<robot name="iiwa14_r820">
  <link name="iiwa_link_0">
    <inertial>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <mass value="7.050"/>
      <inertia ixx="0.028850" ixy="0" ixz="0" iyy="0.028850" iyz="0" izz="0.028552"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.090" length="0.1575"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.090" length="0.1575"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_A1" type="revolute">
    <parent link="iiwa_link_0"/>
    <child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- ±170 deg, 85 deg/s, 320 N·m -->
    <limit lower="-2.967060" upper="2.967060" velocity="1.483530" effort="320"/>
  </joint>
  <link name="iiwa_link_1">
    <inertial>
      <origin xyz="0 0 0.10125" rpy="0 0 0"/>
      <mass value="5.290"/>
      <inertia ixx="0.024557" ixy="0" ixz="0" iyy="0.024557" iyz="0" izz="0.012961"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.070" length="0.2025"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.10125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.070" length="0.2025"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_A2" type="revolute">
    <parent link="iiwa_link_1"/>
    <child link="iiwa_link_2"/>
    <origin xyz="0 0 0.2025" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <!-- ±120 deg, 85 deg/s, 320 N·m -->
    <limit lower="-2.094395" upper="2.094395" velocity="1.483530" effort="320"/>
  </joint>
  <link name="iiwa_link_2">
    <inertial>
      <origin xyz="0 0 0.10225" rpy="0 0 0"/>
      <mass value="5.690"/>
      <inertia ixx="0.026800" ixy="0" ixz="0" iyy="0.026800" iyz="0" izz="0.013941"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.070" length="0.2045"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.10225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.070" length="0.2045"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_A3" type="revolute">
    <parent link="iiwa_link_2"/>
    <child link="iiwa_link_3"/>
    <origin xyz="0 0 0.2045" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- ±170 deg, 100 deg/s, 176 N·m -->
    <limit lower="-2.967060" upper="2.967060" velocity="1.745329" effort="176"/>
  </joint>
  <link name="iiwa_link_3">
    <inertial>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <mass value="3.460"/>
      <inertia ixx="0.017045" ixy="0" ixz="0" iyy="0.017045" iyz="0" izz="0.007309"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2155"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2155"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_A4" type="revolute">
    <parent link="iiwa_link_3"/>
    <child link="iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <!-- ±120 deg, 75 deg/s, 176 N·m -->
    <limit lower="-2.094395" upper="2.094395" velocity="1.308997" effort="176"/>
  </joint>
  <link name="iiwa_link_4">
    <inertial>
      <origin xyz="0 0 0.09225" rpy="0 0 0"/>
      <mass value="4.120"/>
      <inertia ixx="0.016039" ixy="0" ixz="0" iyy="0.016039" iyz="0" izz="0.008704"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.09225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.1845"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.09225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.1845"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_A5" type="revolute">
    <parent link="iiwa_link_4"/>
    <child link="iiwa_link_5"/>
    <origin xyz="0 0 0.1845" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- ±170 deg, 130 deg/s, 110 N·m -->
    <limit lower="-2.967060" upper="2.967060" velocity="2.268928" effort="110"/>
  </joint>
  <link name="iiwa_link_5">
    <inertial>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <mass value="1.560"/>
      <inertia ixx="0.007441" ixy="0" ixz="0" iyy="0.007441" iyz="0" izz="0.002808"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.060" length="0.2155"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.060" length="0.2155"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_A6" type="revolute">
    <parent link="iiwa_link_5"/>
    <child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <!-- ±120 deg, 135 deg/s, 40 N·m -->
    <limit lower="-2.094395" upper="2.094395" velocity="2.356194" effort="40"/>
  </joint>
  <link name="iiwa_link_6">
    <inertial>
      <origin xyz="0 0 0.04050" rpy="0 0 0"/>
      <mass value="2.460"/>
      <inertia ixx="0.003559" ixy="0" ixz="0" iyy="0.003559" iyz="0" izz="0.004428"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.04050" rpy="0 0 0"/>
      <geometry><cylinder radius="0.060" length="0.0810"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.04050" rpy="0 0 0"/>
      <geometry><cylinder radius="0.060" length="0.0810"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_A7" type="revolute">
    <parent link="iiwa_link_6"/>
    <child link="iiwa_link_7"/>
    <origin xyz="0 0 0.0810" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- ±175 deg, 135 deg/s, 40 N·m -->
    <limit lower="-3.054326" upper="3.054326" velocity="2.356194" effort="40"/>
  </joint>
  <link name="iiwa_link_7">
    <inertial>
      <origin xyz="0 0 0.02250" rpy="0 0 0"/>
      <mass value="0.270"/>
      <inertia ixx="0.000214" ixy="0" ixz="0" iyy="0.000214" iyz="0" izz="0.000338"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.02250" rpy="0 0 0"/>
      <geometry><cylinder radius="0.050" length="0.0450"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.02250" rpy="0 0 0"/>
      <geometry><cylinder radius="0.050" length="0.0450"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_flange_joint" type="fixed">
    <parent link="iiwa_link_7"/>
    <child link="iiwa_flange"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
  <link name="iiwa_flange"/>
  <joint name="tcp_screwdriver_joint" type="fixed">
    <parent link="iiwa_flange"/>
    <child link="tcp_screwdriver"/>
    <origin xyz="0 0 0.30" rpy="0 0 0"/>
  </joint>
  <link name="tcp_screwdriver"/>
  <joint name="tcp_gripper_joint" type="fixed">
    <parent link="iiwa_flange"/>
    <child link="tcp_gripper"/>
    <origin xyz="0 0 0.16" rpy="0 0 0"/>
  </joint>
  <link name="tcp_gripper"/>
</robot>
