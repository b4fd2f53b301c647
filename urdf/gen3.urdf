<?xml version="1.0"?>
<!-- Gen3-class 7-joint arm with four continuous joints, written for this project from the
     published classic Denavit-Hartenberg table of the Kinova Gen3 7-DoF (user guide,
     "Denavit-Hartenberg parameters"): a base frame turned by pi about x, then
       joint   alpha [rad]   a [m]   d [m]                     theta
       1       pi/2          0       -(0.1564 + 0.1284)        q1
       2       pi/2          0       -(0.0054 + 0.0064)        q2 + pi
       3       pi/2          0       -(0.2104 + 0.2104)        q3 + pi
       4       pi/2          0       -(0.0064 + 0.0064)        q4 + pi
       5       pi/2          0       -(0.2084 + 0.1059)        q5 + pi
       6       pi/2          0       0                         q6 + pi
       7       pi            0       -(0.1059 + 0.0615)        q7 + pi
     with T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i).  Each link frame is DH frame i-1 turned
     by q_i, so the joint i+1 origin is Rz(offset_i) Tz(d_i) Rx(alpha_i): xyz = (0, 0, d_i),
     rpy = (alpha_i, 0, offset_i); "tool" is DH frame 7, at the flange.  At q = 0 the arm
     stands straight up, the flange 1.1873 m above the base.  Joints 1, 3, 5 and 7 turn without
     limit (continuous); joints 2, 4 and 6 are limited to +-2.41, +-2.66 and +-2.23 rad.
     Visuals are primitives (a cylinder along each link); masses and inertias are plausible
     round figures, not measured. -->
<robot name="gen3">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.15 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.01"/>
      <geometry><cylinder radius="0.06" length="0.02"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <link name="link_1">
    <visual>
      <origin xyz="0 0 -0.1424"/>
      <geometry><cylinder radius="0.045" length="0.2848"/></geometry>
      <material name="grey"/>
    </visual>
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.002"/>
    </inertial>
  </link>

  <link name="link_2">
    <visual>
      <origin xyz="0 0 -0.0059"/>
      <geometry><cylinder radius="0.045" length="0.0118"/></geometry>
      <material name="grey"/>
    </visual>
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.002"/>
    </inertial>
  </link>

  <link name="link_3">
    <visual>
      <origin xyz="0 0 -0.2104"/>
      <geometry><cylinder radius="0.045" length="0.4208"/></geometry>
      <material name="grey"/>
    </visual>
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.002"/>
    </inertial>
  </link>

  <link name="link_4">
    <visual>
      <origin xyz="0 0 -0.0064"/>
      <geometry><cylinder radius="0.045" length="0.0128"/></geometry>
      <material name="grey"/>
    </visual>
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.002"/>
    </inertial>
  </link>

  <link name="link_5">
    <visual>
      <origin xyz="0 0 -0.15715"/>
      <geometry><cylinder radius="0.045" length="0.3143"/></geometry>
      <material name="grey"/>
    </visual>
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.002"/>
    </inertial>
  </link>

  <link name="link_6">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.002"/>
    </inertial>
  </link>

  <link name="link_7">
    <visual>
      <origin xyz="0 0 -0.0837"/>
      <geometry><cylinder radius="0.045" length="0.1674"/></geometry>
      <material name="grey"/>
    </visual>
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.002"/>
    </inertial>
  </link>

  <link name="tool">
    <visual>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="orange"/>
    </visual>
  </link>

  <joint name="joint_1" type="continuous">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0" rpy="3.141592653589793 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="39" velocity="1.39"/>
  </joint>

  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 -0.2848" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.41" upper="2.41" effort="39" velocity="1.39"/>
  </joint>

  <joint name="joint_3" type="continuous">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 -0.0118" rpy="1.5707963267948966 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit effort="39" velocity="1.39"/>
  </joint>

  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0 -0.4208" rpy="1.5707963267948966 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.66" upper="2.66" effort="39" velocity="1.39"/>
  </joint>

  <joint name="joint_5" type="continuous">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0 0 -0.0128" rpy="1.5707963267948966 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit effort="39" velocity="1.39"/>
  </joint>

  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0 0 -0.3143" rpy="1.5707963267948966 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.23" upper="2.23" effort="39" velocity="1.39"/>
  </joint>

  <joint name="joint_7" type="continuous">
    <parent link="link_6"/>
    <child link="link_7"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit effort="39" velocity="1.39"/>
  </joint>

  <joint name="tool_joint" type="fixed">
    <parent link="link_7"/>
    <child link="tool"/>
    <origin xyz="0 0 -0.1674" rpy="3.141592653589793 0 3.141592653589793"/>
  </joint>
</robot>
