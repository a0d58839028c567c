<?xml version="1.0"?>
<!-- M300 RTK class quadrotor (see sim/params.py for the numbers and their sources).
     Body frame FLU: x forward, y left, z up. Rotors in X configuration at 0.4475 m.
     The gimbal pitch joint turns about the body y axis; joint angle q = -gimbal pitch
     (q = +pi/2 looks straight down). The camera link's x axis is the optical axis. -->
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
  <link name="gimbal">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.003"/>
    </inertial>
    <visual><geometry><box size="0.12 0.12 0.12"/></geometry></visual>
  </link>
  <joint name="gimbal_pitch" type="revolute">
    <parent link="base"/>
    <child link="gimbal"/>
    <origin xyz="0.15 0 -0.18" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.5236" upper="1.5708" effort="50" velocity="1.0472"/>
  </joint>
</robot>
