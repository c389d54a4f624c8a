<?xml version="1.0"?>
<!-- A small aerial manipulator for tests/test_robot_urdf.py.
     The root link (the UAV body) has its CoG off the link origin and a mesh that does not
     exist; a battery is fixed to it (Pinocchio merges it into the root body, B must not move);
     the arm has one revolute, one continuous and one prismatic joint, then a fixed tool. -->
<robot name="uam_fixture">
  <link name="uav_body">
    <inertial>
      <origin xyz="0.01 -0.02 0.03" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.025" iyz="0" izz="0.04"/>
    </inertial>
    <visual>
      <geometry><mesh filename="package://does_not_exist/meshes/uav_body.dae"/></geometry>
    </visual>
    <collision>
      <geometry><mesh filename="/nonexistent/uav_body.stl"/></geometry>
    </collision>
  </link>

  <link name="battery">
    <inertial>
      <origin xyz="0 0 0.01"/>
      <mass value="0.3"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <joint name="battery_mount" type="fixed">
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <parent link="uav_body"/>
    <child link="battery"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 -0.08"/>
      <mass value="0.2"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <origin xyz="0.05 0 -0.04" rpy="0 0 0"/>
    <parent link="uav_body"/>
    <child link="link1"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.2" effort="5" velocity="2.0"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.03 0.01 -0.06"/>
      <mass value="0.15"/>
      <inertia ixx="0.0004" ixy="0.00002" ixz="0" iyy="0.0004" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <joint name="wrist_roll" type="continuous">
    <origin xyz="0 0 -0.16" rpy="0.3 0 0.2"/>
    <parent link="link1"/>
    <child link="link2"/>
    <axis xyz="0 0 1"/>
    <limit effort="2" velocity="3.0"/>
  </joint>

  <link name="slider">
    <inertial>
      <origin xyz="0 0 -0.02"/>
      <mass value="0.1"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.00005"/>
    </inertial>
  </link>
  <joint name="extension" type="prismatic">
    <origin xyz="0.02 0 -0.1" rpy="0 0.4 0"/>
    <parent link="link2"/>
    <child link="slider"/>
    <axis xyz="0.6 0 -0.8"/>
    <limit lower="0" upper="0.2" effort="10" velocity="0.5"/>
  </joint>

  <link name="tool">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.00001"/>
    </inertial>
  </link>
  <joint name="tool_mount" type="fixed">
    <origin xyz="0 0 -0.05" rpy="0 0 0"/>
    <parent link="slider"/>
    <child link="tool"/>
  </joint>
</robot>
