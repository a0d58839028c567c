<?xml version="1.0"?>
<!-- M300 RTK class quadrotor (see sim/params.py for the numbers and their sources).
     Body frame FLU: x forward, y left, z up. Rotors in X configuration at 0.4475 m.
     A two-axis stabilised gimbal: a roll joint about the body x axis cancels the body's roll, then
     the pitch joint about y sets the camera pitch and cancels the body's pitch (sim/vehicle.py).
     The camera link's x axis is the optical axis. -->
<robot name="m300">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="6.3"/>
      <inertia ixx="0.27" ixy="0" ixz="0" iyy="0.27" iyz="0" izz="0.50"/>
    </inertial>
    <visual><geometry><box size="0.45 0.35 0.20"/></geometry></visual>
    <collision><geometry><box size="0.45 0.35 0.20"/></geometry></collision>
    <collision><origin xyz="0.3164 0.3164 0.03"/><geometry><cylinder radius="0.2667" length="0.04"/></geometry></collision>
    <collision><origin xyz="-0.3164 0.3164 0.03"/><geometry><cylinder radius="0.2667" length="0.04"/></geometry></collision>
    <collision><origin xyz="-0.3164 -0.3164 0.03"/><geometry><cylinder radius="0.2667" length="0.04"/></geometry></collision>
    <collision><origin xyz="0.3164 -0.3164 0.03"/><geometry><cylinder radius="0.2667" length="0.04"/></geometry></collision>
  </link>
  <link name="gimbal_yoke">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <joint name="gimbal_roll" type="revolute">
    <parent link="base"/>
    <child link="gimbal_yoke"/>
    <origin xyz="0.15 0 -0.18" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" effort="50" velocity="3.0"/>
  </joint>
  <link name="gimbal">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.7"/>
      <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.003"/>
    </inertial>
    <visual><geometry><box size="0.12 0.12 0.12"/></geometry></visual>
  </link>
  <joint name="gimbal_pitch" type="revolute">
    <parent link="gimbal_yoke"/>
    <child link="gimbal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="2.2" effort="50" velocity="3.0"/>
  </joint>
</robot>
