<?xml version="1.0"?>
<!-- The UR5-class arm of urdf/ur5.urdf with collision geometry (whole-body collisions,
     docs/design.md §1.11), an approximation: each link's <collision> elements are its visual
     primitives, cylinders (the joint housings) and boxes (the tubes), whose lengths are the
     link lengths of the joint origins (the DH a and d of the table below) and whose radii are
     the visuals' (0.075 m at the base, 0.06 m shoulder and upper arm, 0.05 m elbow, 0.045 m
     wrists 1-2, 0.0375 m wrist 3, tubes 0.08 and 0.06 m square): the size of the UR5's
     housings, not a scan of its shell; they were not checked against a drawing.  The tool's
     0.02 m ball is kept.  Everything else is ur5.urdf's, unchanged. -->
<!-- UR5-class 6R arm, written for this project from the UR5's published standard
     Denavit-Hartenberg parameters (Universal Robots, CB3 manual, appendix "Robot Parameter",
     table "Denavit-Hartenberg parameters for the UR5 serie 3"):
       joint   a [m]      d [m]      alpha [rad]
       1       0          0.089159   pi/2
       2      -0.425      0          0
       3      -0.39225    0          0
       4       0          0.10915    pi/2
       5       0          0.09465   -pi/2
       6       0          0.0823     0
     with T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i) and theta_i the joint position (no
     offsets).  Each link frame is the DH frame i-1 turned by theta_i, so the joint i+1 origin
     is xyz = (a_i, 0, d_i), rpy = (alpha_i, 0, 0); "tool" is DH frame 6, at the flange.
     base_link is the DH base frame (the controller's "base"; Universal Robots' own
     ur_description base_link is turned by pi about z from it).  Position limits are the
     published +-2 pi (+-360 degrees) of every joint.  Masses are the published link masses;
     the inertias are those of solid cylinders around the links (plausible, not measured).
     Visuals are primitives. -->
<robot name="ur5">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.15 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.01"/>
      <geometry><cylinder radius="0.075" length="0.02"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.01"/>
      <geometry><cylinder radius="0.075" length="0.02"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 -0.01"/>
      <mass value="4.0"/>
      <inertia ixx="0.004433" ixy="0" ixz="0" iyy="0.004433" iyz="0" izz="0.0072"/>
    </inertial>
  </link>

  <link name="shoulder_link">
    <visual>
      <origin xyz="0 0 0.0445795"/>
      <geometry><cylinder radius="0.06" length="0.089159"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0445795"/>
      <geometry><cylinder radius="0.06" length="0.089159"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.0445795"/>
      <mass value="3.7"/>
      <inertia ixx="0.01027" ixy="0" ixz="0" iyy="0.01027" iyz="0" izz="0.00666"/>
    </inertial>
  </link>

  <link name="upper_arm_link">
    <visual>
      <geometry><cylinder radius="0.06" length="0.14"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <geometry><cylinder radius="0.06" length="0.14"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.2125 0 0"/>
      <geometry><box size="0.425 0.08 0.08"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="-0.2125 0 0"/>
      <geometry><box size="0.425 0.08 0.08"/></geometry>
    </collision>
    <inertial>
      <origin xyz="-0.2125 0 0"/>
      <mass value="8.393"/>
      <inertia ixx="0.01511" ixy="0" ixz="0" iyy="0.1339" iyz="0" izz="0.1339"/>
    </inertial>
  </link>

  <link name="forearm_link">
    <visual>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.196125 0 0"/>
      <geometry><box size="0.39225 0.06 0.06"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="-0.196125 0 0"/>
      <geometry><box size="0.39225 0.06 0.06"/></geometry>
    </collision>
    <inertial>
      <origin xyz="-0.196125 0 0"/>
      <mass value="2.275"/>
      <inertia ixx="0.002844" ixy="0" ixz="0" iyy="0.03055" iyz="0" izz="0.03055"/>
    </inertial>
  </link>

  <link name="wrist_1_link">
    <visual>
      <origin xyz="0 0 0.054575"/>
      <geometry><cylinder radius="0.045" length="0.10915"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.054575"/>
      <geometry><cylinder radius="0.045" length="0.10915"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.054575"/>
      <mass value="1.219"/>
      <inertia ixx="0.00208" ixy="0" ixz="0" iyy="0.00208" iyz="0" izz="0.001234"/>
    </inertial>
  </link>

  <link name="wrist_2_link">
    <visual>
      <origin xyz="0 0 0.047325"/>
      <geometry><cylinder radius="0.045" length="0.09465"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.047325"/>
      <geometry><cylinder radius="0.045" length="0.09465"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.047325"/>
      <mass value="1.219"/>
      <inertia ixx="0.00208" ixy="0" ixz="0" iyy="0.00208" iyz="0" izz="0.001234"/>
    </inertial>
  </link>

  <link name="wrist_3_link">
    <visual>
      <origin xyz="0 0 0.04115"/>
      <geometry><cylinder radius="0.0375" length="0.0823"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.04115"/>
      <geometry><cylinder radius="0.0375" length="0.0823"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.04115"/>
      <mass value="0.1879"/>
      <inertia ixx="8.015e-05" ixy="0" ixz="0" iyy="8.015e-05" iyz="0" izz="0.0001321"/>
    </inertial>
  </link>

  <link name="tool">
    <visual>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
  </link>

  <joint name="shoulder_pan" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.15"/>
  </joint>

  <joint name="shoulder_lift" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0.089159" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.15"/>
  </joint>

  <joint name="elbow" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.425 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.15"/>
  </joint>

  <joint name="wrist_1" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.39225 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.2"/>
  </joint>

  <joint name="wrist_2" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0 0.10915" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.2"/>
  </joint>

  <joint name="wrist_3" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.09465" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.2"/>
  </joint>

  <joint name="tool_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool"/>
    <origin xyz="0 0 0.0823"/>
  </joint>
</robot>
