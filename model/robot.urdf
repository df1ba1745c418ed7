<?xml version="1.0"?>
<!--
  capstep humanoid: 13.5 kg, 12 leg DoF (6 per leg), the robot of the paper's
  experiments in size and mass. The one source of truth for the simulator
  (rapier3d-urdf), the estimator and the motion layer (capstep_model::robot).

  Units SI. Frames: x forward, y left, z up. At q = 0 every link frame is
  parallel to the trunk frame B, the legs hang straight down and the soles are
  flat.

  Trunk frame B: origin at the CoM reference point of the paper (§I: "a fixed
  point on the upper body in the center between the hip joints"), i.e. the
  midpoint of the two hip joint centres. The hip joints are at y = +-0.055 m
  (hip spacing 0.11 m, so the 0.10 m wide feet keep a 1 cm gap).

  Chain of each leg, from the hip (joint names match capstep_interfaces
  LegJoints fields with a left_/right_ prefix):
    hip_yaw (z) -> hip_yaw_link -> hip_roll (x) -> hip_roll_link ->
    hip_pitch (y) -> thigh -> knee (y) -> shank -> ankle_pitch (y) ->
    ankle_pitch_link -> ankle_roll (x) -> foot
  The three hip axes intersect at the hip joint centre (spherical hip); the two
  ankle axes intersect at the ankle joint centre. Each DoF is its own revolute
  joint with a small link of real mass between (rapier multibody joints with
  two free angular DoFs panic).
  Thigh 0.28 m (hip centre to knee), shank 0.28 m (knee to ankle), ankle
  centre 0.05 m above the sole; sole centre 0.02 m ahead of the ankle.

  Sign conventions (right-hand rule about the +x/+y/+z axes of the parent
  link, identical for both legs, NOT mirrored):
    hip_pitch < 0 swings the thigh forward; knee > 0 bends the knee (shank
    backward relative to thigh); ankle_pitch < 0 lifts the toes relative to
    the shank. hip_roll > 0 moves the foot to the left (+y); hip_yaw > 0 turns
    the leg to the left. A mirror-symmetric pose has equal pitch/knee angles
    and opposite yaw/roll angles on the two legs.
  Standing pose: hip_pitch -0.3, knee 0.6, ankle_pitch -0.3 rad, all others 0
  on both legs: trunk upright, soles flat, ankle straight below the hip.

  Mass distribution (kg): trunk with head and arms 7.7 (57 %); per leg:
  hip_yaw_link 0.1, hip_roll_link 0.1, thigh 1.3, shank 0.9,
  ankle_pitch_link 0.1, foot 0.4 (2.9 per leg). Total 13.5.
  Inertias are those of the solid primitive drawn as each link's visual, about
  its centre, in the link frame:
    box a x b x c (along x, y, z): Ixx = m(b^2+c^2)/12, Iyy = m(a^2+c^2)/12,
                                   Izz = m(a^2+b^2)/12
    cylinder radius r, length l along z: Ixx = Iyy = m(3r^2+l^2)/12,
                                         Izz = m r^2/2
    sphere radius r: I = 2 m r^2/5
  Generated numbers; keep the formulas above consistent when editing.
-->
<robot name="capstep_humanoid">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="blue"><color rgba="0.2 0.35 0.8 1"/></material>
  <material name="dark"><color rgba="0.15 0.15 0.15 1"/></material>
  <!-- trunk with head and arms (rigid): box 0.12 x 0.22 x 0.32, its bottom at the hip joint height -->
  <link name="trunk">
    <inertial>
      <origin xyz="0 0 0.16" rpy="0 0 0"/>
      <mass value="7.7"/>
      <inertia ixx="0.0967633333" ixy="0" ixz="0" iyy="0.0749466667" iyz="0" izz="0.0402966667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.16" rpy="0 0 0"/>
      <geometry><box size="0.12 0.22 0.32"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.16" rpy="0 0 0"/>
      <geometry><box size="0.12 0.22 0.32"/></geometry>
    </collision>
  </link>
  <!-- left hip yaw about z, at the hip joint centre -->
  <joint name="left_hip_yaw" type="revolute">
    <parent link="trunk"/>
    <child link="left_hip_yaw_link"/>
    <origin xyz="0 0.055 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.8" upper="0.8" effort="20" velocity="7"/>
  </joint>
  <!-- sphere r = 0.03 -->
  <link name="left_hip_yaw_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="3.6e-05" ixy="0" ixz="0" iyy="3.6e-05" iyz="0" izz="3.6e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <!-- left hip roll about x, same centre -->
  <joint name="left_hip_roll" type="revolute">
    <parent link="left_hip_yaw_link"/>
    <child link="left_hip_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" effort="40" velocity="7"/>
  </joint>
  <!-- sphere r = 0.03 -->
  <link name="left_hip_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="3.6e-05" ixy="0" ixz="0" iyy="3.6e-05" iyz="0" izz="3.6e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <!-- left hip pitch about y, same centre -->
  <joint name="left_hip_pitch" type="revolute">
    <parent link="left_hip_roll_link"/>
    <child link="left_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="0.8" effort="40" velocity="7"/>
  </joint>
  <!-- cylinder r = 0.035, l = 0.28 from hip centre to knee -->
  <link name="left_thigh">
    <inertial>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="0.00889145833" ixy="0" ixz="0" iyy="0.00889145833" iyz="0" izz="0.00079625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.28"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.28"/></geometry>
    </collision>
  </link>
  <!-- left knee about y, 0.28 below the hip -->
  <joint name="left_knee" type="revolute">
    <parent link="left_thigh"/>
    <child link="left_shank"/>
    <origin xyz="0 0 -0.28" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="2.4" effort="40" velocity="7"/>
  </joint>
  <!-- cylinder r = 0.03, l = 0.28 from knee to ankle -->
  <link name="left_shank">
    <inertial>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.0060825" ixy="0" ixz="0" iyy="0.0060825" iyz="0" izz="0.000405"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.28"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.28"/></geometry>
    </collision>
  </link>
  <!-- left ankle pitch about y, 0.28 below the knee -->
  <joint name="left_ankle_pitch" type="revolute">
    <parent link="left_shank"/>
    <child link="left_ankle_pitch_link"/>
    <origin xyz="0 0 -0.28" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1" effort="30" velocity="7"/>
  </joint>
  <!-- sphere r = 0.025 -->
  <link name="left_ankle_pitch_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="2.5e-05" ixy="0" ixz="0" iyy="2.5e-05" iyz="0" izz="2.5e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <!-- left ankle roll about x, same centre as ankle pitch -->
  <joint name="left_ankle_roll" type="revolute">
    <parent link="left_ankle_pitch_link"/>
    <child link="left_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" effort="30" velocity="7"/>
  </joint>
  <!-- flat foot: box 0.20 x 0.10 x 0.03, sole 0.05 below the ankle, sole centre 0.02 ahead of it -->
  <link name="left_foot">
    <inertial>
      <origin xyz="0.02 0 -0.035" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.000363333333" ixy="0" ixz="0" iyy="0.00136333333" iyz="0" izz="0.00166666667"/>
    </inertial>
    <visual>
      <origin xyz="0.02 0 -0.035" rpy="0 0 0"/>
      <geometry><box size="0.2 0.1 0.03"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.02 0 -0.035" rpy="0 0 0"/>
      <geometry><box size="0.2 0.1 0.03"/></geometry>
    </collision>
  </link>
  <!-- right hip yaw about z, at the hip joint centre -->
  <joint name="right_hip_yaw" type="revolute">
    <parent link="trunk"/>
    <child link="right_hip_yaw_link"/>
    <origin xyz="0 -0.055 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.8" upper="0.8" effort="20" velocity="7"/>
  </joint>
  <!-- sphere r = 0.03 -->
  <link name="right_hip_yaw_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="3.6e-05" ixy="0" ixz="0" iyy="3.6e-05" iyz="0" izz="3.6e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <!-- right hip roll about x, same centre -->
  <joint name="right_hip_roll" type="revolute">
    <parent link="right_hip_yaw_link"/>
    <child link="right_hip_roll_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" effort="40" velocity="7"/>
  </joint>
  <!-- sphere r = 0.03 -->
  <link name="right_hip_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="3.6e-05" ixy="0" ixz="0" iyy="3.6e-05" iyz="0" izz="3.6e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <!-- right hip pitch about y, same centre -->
  <joint name="right_hip_pitch" type="revolute">
    <parent link="right_hip_roll_link"/>
    <child link="right_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.6" upper="0.8" effort="40" velocity="7"/>
  </joint>
  <!-- cylinder r = 0.035, l = 0.28 from hip centre to knee -->
  <link name="right_thigh">
    <inertial>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="0.00889145833" ixy="0" ixz="0" iyy="0.00889145833" iyz="0" izz="0.00079625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.28"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.28"/></geometry>
    </collision>
  </link>
  <!-- right knee about y, 0.28 below the hip -->
  <joint name="right_knee" type="revolute">
    <parent link="right_thigh"/>
    <child link="right_shank"/>
    <origin xyz="0 0 -0.28" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="2.4" effort="40" velocity="7"/>
  </joint>
  <!-- cylinder r = 0.03, l = 0.28 from knee to ankle -->
  <link name="right_shank">
    <inertial>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.0060825" ixy="0" ixz="0" iyy="0.0060825" iyz="0" izz="0.000405"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.28"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.28"/></geometry>
    </collision>
  </link>
  <!-- right ankle pitch about y, 0.28 below the knee -->
  <joint name="right_ankle_pitch" type="revolute">
    <parent link="right_shank"/>
    <child link="right_ankle_pitch_link"/>
    <origin xyz="0 0 -0.28" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1" effort="30" velocity="7"/>
  </joint>
  <!-- sphere r = 0.025 -->
  <link name="right_ankle_pitch_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="2.5e-05" ixy="0" ixz="0" iyy="2.5e-05" iyz="0" izz="2.5e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="dark"/>
    </visual>
  </link>
  <!-- right ankle roll about x, same centre as ankle pitch -->
  <joint name="right_ankle_roll" type="revolute">
    <parent link="right_ankle_pitch_link"/>
    <child link="right_foot"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" effort="30" velocity="7"/>
  </joint>
  <!-- flat foot: box 0.20 x 0.10 x 0.03, sole 0.05 below the ankle, sole centre 0.02 ahead of it -->
  <link name="right_foot">
    <inertial>
      <origin xyz="0.02 0 -0.035" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.000363333333" ixy="0" ixz="0" iyy="0.00136333333" iyz="0" izz="0.00166666667"/>
    </inertial>
    <visual>
      <origin xyz="0.02 0 -0.035" rpy="0 0 0"/>
      <geometry><box size="0.2 0.1 0.03"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.02 0 -0.035" rpy="0 0 0"/>
      <geometry><box size="0.2 0.1 0.03"/></geometry>
    </collision>
  </link>
</robot>
