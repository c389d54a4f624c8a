<?xml version="1.0"?>
<!-- A quadrotor (1.6 kg) with a 4-DOF arm below it (shoulder yaw, then three pitch joints)
     and a gripper frame, shipped with uamqp so that the URDF examples and docs/guide pages run
     without the robots extra (importlib.resources.files("uamqp.robot") / "data" /
     "quad_arm4.urdf"). The root link is the UAV; its inertial origin is the UAV CoG. SI units. -->
<robot name="quad_arm4">
  <link name="uav">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.021" ixy="0" ixz="0" iyy="0.021" iyz="0" izz="0.038"/>
    </inertial>
  </link>

  <link name="turret">
    <inertial>
      <origin xyz="0 0 -0.02"/>
      <mass value="0.08"/>
      <inertia ixx="2e-5" ixy="0" ixz="0" iyy="2e-5" iyz="0" izz="1e-5"/>
    </inertial>
  </link>
  <joint name="shoulder_yaw" type="revolute">
    <origin xyz="0 0 -0.06" rpy="0 0 0"/>
    <parent link="uav"/>
    <child link="turret"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="2" velocity="3.0"/>
  </joint>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0 0 -0.07"/>
      <mass value="0.12"/>
      <inertia ixx="2.2e-4" ixy="0" ixz="0" iyy="2.2e-4" iyz="0" izz="2e-5"/>
    </inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <origin xyz="0 0 -0.04" rpy="0 0 0"/>
    <parent link="turret"/>
    <child link="upper_arm"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="2" velocity="3.0"/>
  </joint>

  <link name="forearm">
    <inertial>
      <origin xyz="0 0 -0.06"/>
      <mass value="0.09"/>
      <inertia ixx="1.2e-4" ixy="0" ixz="0" iyy="1.2e-4" iyz="0" izz="1e-5"/>
    </inertial>
  </link>
  <joint name="elbow" type="revolute">
    <origin xyz="0 0 -0.14" rpy="0 0 0"/>
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.2" upper="2.2" effort="1.5" velocity="3.0"/>
  </joint>

  <link name="wrist_link">
    <inertial>
      <origin xyz="0 0 -0.03"/>
      <mass value="0.05"/>
      <inertia ixx="2e-5" ixy="0" ixz="0" iyy="2e-5" iyz="0" izz="5e-6"/>
    </inertial>
  </link>
  <joint name="wrist" type="revolute">
    <origin xyz="0 0 -0.12" rpy="0 0 0"/>
    <parent link="forearm"/>
    <child link="wrist_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.8" upper="1.8" effort="1" velocity="3.0"/>
  </joint>

  <link name="gripper"/>
  <joint name="gripper_mount" type="fixed">
    <origin xyz="0 0 -0.06" rpy="0 0 0"/>
    <parent link="wrist_link"/>
    <child link="gripper"/>
  </joint>
</robot>
