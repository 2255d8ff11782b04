<?xml version="1.0"?>
<!--
  gimbalpin default rig: a quadrotor (frame B = base_link) carrying a perfect 2-axis stabilizer
  (frame S = stabilizer_link) and a 2-axis yaw/pitch gimbal (frame C = camera_link).

  Conventions (see README "Frames and conventions"):
    * W: z up, gravity -z. B: x forward, y left, z up. The root of the model is a free-flyer,
      added by the loader (gimbalpin.Rig), not written here.
    * stabilizer_roll (axis x) then stabilizer_pitch (axis y): the note's R_WS = R_WB Rx(-roll) Ry(-pitch)
      (equation (3)). Its origin is the stabilizer offset B_t_S, non-zero in all three components.
    * gimbal_yaw (axis z, angle alpha) then gimbal_pitch (axis y, angle beta), both at the stabilizer
      origin (the note: "the camera frame C does not have any translation from the S frame"), so
      R_WC = R_WS Rz(alpha) Ry(beta) (equation (10)). Positive beta tilts the optical axis (x of C) down.
    * camera_optical_frame: ROS optical convention, z forward, x right, y down.

  Limits: the stabilizer is perfect (+-pi). The gimbal limits are those of a common 2-axis payload
  gimbal: pan +-165 deg, tilt from 30 deg up (beta = -30 deg) to 120 deg down (beta = +120 deg).
  Masses [kg] and inertias [kg m^2] are plausible values for a 1.5 kg quadrotor with a 0.25 kg gimbal
  camera; inertias are those of the boxes and cylinders drawn.
-->
<robot name="uav_gimbal">
  <material name="body_grey"><color rgba="0.25 0.27 0.30 1.0"/></material>
  <material name="arm_black"><color rgba="0.08 0.08 0.08 1.0"/></material>
  <material name="rotor_front"><color rgba="0.90 0.35 0.10 0.85"/></material>
  <material name="rotor_back"><color rgba="0.55 0.60 0.65 0.85"/></material>
  <material name="gimbal_silver"><color rgba="0.70 0.72 0.75 1.0"/></material>
  <material name="camera_dark"><color rgba="0.12 0.12 0.14 1.0"/></material>
  <material name="lens_blue"><color rgba="0.10 0.30 0.75 1.0"/></material>

  <!-- ============================ body B ============================ -->
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0290" ixy="0" ixz="0" iyy="0.0290" iyz="0" izz="0.0550"/>
    </inertial>
    <!-- central hull -->
    <visual name="hull">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.20 0.12 0.07"/></geometry>
      <material name="body_grey"/>
    </visual>
    <!-- two diagonal arms, X configuration -->
    <visual name="arm_front_left_back_right">
      <origin xyz="0 0 0.02" rpy="0 0 0.785398163397"/>
      <geometry><box size="0.46 0.025 0.02"/></geometry>
      <material name="arm_black"/>
    </visual>
    <visual name="arm_front_right_back_left">
      <origin xyz="0 0 0.02" rpy="0 0 -0.785398163397"/>
      <geometry><box size="0.46 0.025 0.02"/></geometry>
      <material name="arm_black"/>
    </visual>
    <!-- motors -->
    <visual name="motor_front_left"><origin xyz="0.163 0.163 0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.035"/></geometry><material name="arm_black"/></visual>
    <visual name="motor_front_right"><origin xyz="0.163 -0.163 0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.035"/></geometry><material name="arm_black"/></visual>
    <visual name="motor_back_left"><origin xyz="-0.163 0.163 0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.035"/></geometry><material name="arm_black"/></visual>
    <visual name="motor_back_right"><origin xyz="-0.163 -0.163 0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.035"/></geometry><material name="arm_black"/></visual>
    <!-- rotor discs (front pair orange, so the heading is visible) -->
    <visual name="rotor_front_left"><origin xyz="0.163 0.163 0.066" rpy="0 0 0"/>
      <geometry><cylinder radius="0.115" length="0.006"/></geometry><material name="rotor_front"/></visual>
    <visual name="rotor_front_right"><origin xyz="0.163 -0.163 0.066" rpy="0 0 0"/>
      <geometry><cylinder radius="0.115" length="0.006"/></geometry><material name="rotor_front"/></visual>
    <visual name="rotor_back_left"><origin xyz="-0.163 0.163 0.066" rpy="0 0 0"/>
      <geometry><cylinder radius="0.115" length="0.006"/></geometry><material name="rotor_back"/></visual>
    <visual name="rotor_back_right"><origin xyz="-0.163 -0.163 0.066" rpy="0 0 0"/>
      <geometry><cylinder radius="0.115" length="0.006"/></geometry><material name="rotor_back"/></visual>
    <!-- landing gear -->
    <visual name="skid_left"><origin xyz="0 0.09 -0.11" rpy="0 0 0"/>
      <geometry><box size="0.26 0.012 0.012"/></geometry><material name="arm_black"/></visual>
    <visual name="skid_right"><origin xyz="0 -0.09 -0.11" rpy="0 0 0"/>
      <geometry><box size="0.26 0.012 0.012"/></geometry><material name="arm_black"/></visual>
    <visual name="strut_left"><origin xyz="0 0.075 -0.07" rpy="-0.36 0 0"/>
      <geometry><box size="0.012 0.012 0.085"/></geometry><material name="arm_black"/></visual>
    <visual name="strut_right"><origin xyz="0 -0.075 -0.07" rpy="0.36 0 0"/>
      <geometry><box size="0.012 0.012 0.085"/></geometry><material name="arm_black"/></visual>
    <!-- gimbal mount post, from the hull down to the stabilizer (joint origin 0.12 -0.03 -0.09) -->
    <visual name="gimbal_mount">
      <origin xyz="0.12 -0.03 -0.03" rpy="0 0 0"/>
      <geometry><box size="0.03 0.03 0.05"/></geometry>
      <material name="gimbal_silver"/>
    </visual>
  </link>

  <!-- ======================= stabilizer (perfect) ======================= -->
  <joint name="stabilizer_roll" type="revolute">
    <parent link="base_link"/>
    <child link="stabilizer_roll_link"/>
    <!-- B_t_S [m]: forward, to the right, below the body centre -->
    <origin xyz="0.12 -0.03 -0.09" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="2.0" velocity="1000.0"/>
  </joint>
  <link name="stabilizer_roll_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="4.0e-6" ixy="0" ixz="0" iyy="4.0e-6" iyz="0" izz="6.0e-6"/>
    </inertial>
    <visual name="roll_motor">
      <origin xyz="0 0 0.07" rpy="0 1.5707963267949 0"/>
      <geometry><cylinder radius="0.014" length="0.02"/></geometry>
      <material name="gimbal_silver"/>
    </visual>
  </link>

  <joint name="stabilizer_pitch" type="revolute">
    <parent link="stabilizer_roll_link"/>
    <child link="stabilizer_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="2.0" velocity="1000.0"/>
  </joint>
  <link name="stabilizer_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="4.0e-6" ixy="0" ixz="0" iyy="6.0e-6" iyz="0" izz="4.0e-6"/>
    </inertial>
    <visual name="pitch_motor">
      <origin xyz="0 0 0.055" rpy="1.5707963267949 0 0"/>
      <geometry><cylinder radius="0.014" length="0.02"/></geometry>
      <material name="gimbal_silver"/>
    </visual>
    <visual name="yaw_motor">
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.018" length="0.012"/></geometry>
      <material name="gimbal_silver"/>
    </visual>
  </link>

  <!-- ========================= 2-axis gimbal ========================= -->
  <joint name="gimbal_yaw" type="revolute">
    <parent link="stabilizer_link"/>
    <child link="gimbal_yaw_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8797932657906435" upper="2.8797932657906435" effort="1.0" velocity="6.0"/>
  </joint>
  <link name="gimbal_yaw_link">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="2.0e-5" ixy="0" ixz="0" iyy="1.0e-5" iyz="0" izz="2.0e-5"/>
    </inertial>
    <!-- the yoke: a bar across, two arms down to the pitch axis -->
    <visual name="yoke_bar">
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><box size="0.02 0.09 0.008"/></geometry>
      <material name="gimbal_silver"/>
    </visual>
    <visual name="yoke_left">
      <origin xyz="0 0.042 0.012" rpy="0 0 0"/>
      <geometry><box size="0.02 0.006 0.036"/></geometry>
      <material name="gimbal_silver"/>
    </visual>
    <visual name="yoke_right">
      <origin xyz="0 -0.042 0.012" rpy="0 0 0"/>
      <geometry><box size="0.02 0.006 0.036"/></geometry>
      <material name="gimbal_silver"/>
    </visual>
  </link>

  <joint name="gimbal_pitch" type="revolute">
    <parent link="gimbal_yaw_link"/>
    <child link="camera_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.5235987755982988" upper="2.0943951023931953" effort="1.0" velocity="6.0"/>
  </joint>
  <link name="camera_link">
    <inertial>
      <origin xyz="0.005 0 0" rpy="0 0 0"/>
      <mass value="0.16"/>
      <inertia ixx="6.0e-5" ixy="0" ixz="0" iyy="7.0e-5" iyz="0" izz="7.0e-5"/>
    </inertial>
    <!-- camera body, centred on the rotation centre of the gimbal; x is the optical axis -->
    <visual name="camera_body">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.06 0.07 0.04"/></geometry>
      <material name="camera_dark"/>
    </visual>
    <visual name="lens">
      <origin xyz="0.04 0 0" rpy="0 1.5707963267949 0"/>
      <geometry><cylinder radius="0.016" length="0.022"/></geometry>
      <material name="lens_blue"/>
    </visual>
  </link>

  <!-- ROS optical frame: z forward (= x of camera_link), x right, y down -->
  <joint name="camera_optical_joint" type="fixed">
    <parent link="camera_link"/>
    <child link="camera_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
  <link name="camera_optical_frame"/>
</robot>
