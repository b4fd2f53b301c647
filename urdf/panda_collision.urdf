<?xml version="1.0"?>
<!-- The Panda-class arm of urdf/panda.urdf with collision geometry (whole-body collisions,
     docs/design.md §1.11), an approximation: each link's <collision> elements are its visual
     primitives, cylinders of radius 0.06 m (links 0-4, the 0.333 m column of link 0 from
     d1) and 0.05 m (links 5-7) at the joints and boxes along the offsets of the joint origins
     (the DH a and d: 0.316, 0.0825, 0.384, 0.088 m), the hand a 0.04 x 0.2 x 0.06 m box and
     the fingers 0.02 x 0.02 x 0.045 m: the size of the Panda's housings, not a scan of its
     shell; they were not checked against a drawing.  Everything else is panda.urdf's,
     unchanged. -->
<!-- Panda-class 7R arm with a two-finger hand, written for this project from Franka's
     published modified (Craig) Denavit-Hartenberg parameters and joint limits (Franka Control
     Interface documentation, "Robot and interface specifications",
     https://frankaemika.github.io/docs/control_parameters.html):
       joint    a [m]     d [m]    alpha [rad]   limits [rad]
       1        0         0.333    0             -2.8973 .. 2.8973
       2        0         0       -pi/2          -1.7628 .. 1.7628
       3        0         0.316    pi/2          -2.8973 .. 2.8973
       4        0.0825    0        pi/2          -3.0718 .. -0.0698
       5       -0.0825    0.384   -pi/2          -2.8973 .. 2.8973
       6        0         0        pi/2          -0.0175 .. 3.7525
       7        0.088     0        pi/2          -2.8973 .. 2.8973
       flange   0         0.107    0
     with T_i = Rx(alpha_i) Tx(a_i) Rz(theta_i) Tz(d_i) (the table's a and alpha precede the
     joint's rotation).  Link i is DH frame i, so the joint i origin is
     xyz = Rx(alpha_i) (a_i, 0, d_i), rpy = (alpha_i, 0, 0).  The hand, as in Franka's
     franka_description: turned by -pi/4 about the flange z; the fingers slide along +-y of
     the hand from 0.0584 m above it, each 0 .. 0.04 m (independent joints here, not mimic:
     a later feature locks them); "tool" is the point between the fingertips, 0.1034 m
     beyond the flange along its z.  Masses are the published ones where given (links 1-7,
     hand); inertias are of solid cylinders and boxes around the links (plausible, not
     measured).  Visuals are primitives. -->
<robot name="panda">
  <material name="white"><color rgba="0.9 0.9 0.92 1"/></material>
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.15 1"/></material>

  <link name="panda_link0">
    <visual>
      <origin xyz="0 0 0.1665"/>
      <geometry><cylinder radius="0.06" length="0.333"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1665"/>
      <geometry><cylinder radius="0.06" length="0.333"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.1"/>
      <mass value="2.8"/>
      <inertia ixx="0.01801" ixy="0" ixz="0" iyy="0.01801" iyz="0" izz="0.00686"/>
    </inertial>
  </link>

  <link name="panda_link1">
    <visual>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
    <inertial>
      <mass value="4.970684"/>
      <inertia ixx="0.03695" ixy="0" ixz="0" iyy="0.03695" iyz="0" izz="0.008947"/>
    </inertial>
  </link>

  <link name="panda_link2">
    <visual>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.158 0"/>
      <geometry><box size="0.08 0.316 0.08"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 -0.158 0"/>
      <geometry><box size="0.08 0.316 0.08"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 -0.1 0"/>
      <mass value="0.646926"/>
      <inertia ixx="0.001795" ixy="0" ixz="0" iyy="0.001164" iyz="0" izz="0.001795"/>
    </inertial>
  </link>

  <link name="panda_link3">
    <visual>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.04125 0 0"/>
      <geometry><box size="0.0825 0.07 0.07"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0.04125 0 0"/>
      <geometry><box size="0.0825 0.07 0.07"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.04 0 0"/>
      <mass value="3.228604"/>
      <inertia ixx="0.01972" ixy="0" ixz="0" iyy="0.01972" iyz="0" izz="0.005811"/>
    </inertial>
  </link>

  <link name="panda_link4">
    <visual>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.04125 0 0"/>
      <geometry><box size="0.0825 0.07 0.07"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="-0.04125 0 0"/>
      <geometry><box size="0.0825 0.07 0.07"/></geometry>
    </collision>
    <visual>
      <origin xyz="-0.0825 0.192 0"/>
      <geometry><box size="0.07 0.384 0.07"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="-0.0825 0.192 0"/>
      <geometry><box size="0.07 0.384 0.07"/></geometry>
    </collision>
    <inertial>
      <origin xyz="-0.04 0.05 0"/>
      <mass value="3.587895"/>
      <inertia ixx="0.009956" ixy="0" ixz="0" iyy="0.009956" iyz="0" izz="0.006458"/>
    </inertial>
  </link>

  <link name="panda_link5">
    <visual>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 -0.1"/>
      <mass value="1.225946"/>
      <inertia ixx="0.0103" ixy="0" ixz="0" iyy="0.0103" iyz="0" izz="0.002207"/>
    </inertial>
  </link>

  <link name="panda_link6">
    <visual>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.044 0 0"/>
      <geometry><box size="0.088 0.06 0.06"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0.044 0 0"/>
      <geometry><box size="0.088 0.06 0.06"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.044 0 0"/>
      <mass value="1.666555"/>
      <inertia ixx="0.002083" ixy="0" ixz="0" iyy="0.003041" iyz="0" izz="0.003041"/>
    </inertial>
  </link>

  <link name="panda_link7">
    <visual>
      <origin xyz="0 0 0.0535"/>
      <geometry><cylinder radius="0.05" length="0.107"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.0535"/>
      <geometry><cylinder radius="0.05" length="0.107"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="0.735522"/>
      <inertia ixx="0.001073" ixy="0" ixz="0" iyy="0.001073" iyz="0" izz="0.0009194"/>
    </inertial>
  </link>

  <link name="panda_link8"/>

  <link name="panda_hand">
    <visual>
      <origin xyz="0 0 0.03"/>
      <geometry><box size="0.04 0.2 0.06"/></geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.03"/>
      <geometry><box size="0.04 0.2 0.06"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.03"/>
      <mass value="0.73"/>
      <inertia ixx="0.002652" ixy="0" ixz="0" iyy="0.000317" iyz="0" izz="0.002531"/>
    </inertial>
  </link>

  <link name="panda_leftfinger">
    <visual>
      <origin xyz="0 0.01 0.0225"/>
      <geometry><box size="0.02 0.02 0.045"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0.01 0.0225"/>
      <geometry><box size="0.02 0.02 0.045"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0.01 0.0225"/>
      <mass value="0.015"/>
      <inertia ixx="3.03e-06" ixy="0" ixz="0" iyy="3.03e-06" iyz="0" izz="1.0e-06"/>
    </inertial>
  </link>

  <link name="panda_rightfinger">
    <visual>
      <origin xyz="0 -0.01 0.0225"/>
      <geometry><box size="0.02 0.02 0.045"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 -0.01 0.0225"/>
      <geometry><box size="0.02 0.02 0.045"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 -0.01 0.0225"/>
      <mass value="0.015"/>
      <inertia ixx="3.03e-06" ixy="0" ixz="0" iyy="3.03e-06" iyz="0" izz="1.0e-06"/>
    </inertial>
  </link>

  <link name="tool">
    <visual>
      <geometry><sphere radius="0.01"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <geometry><sphere radius="0.01"/></geometry>
    </collision>
  </link>

  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/>
    <child link="panda_link1"/>
    <origin xyz="0 0 0.333"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>

  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/>
    <child link="panda_link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" effort="87" velocity="2.175"/>
  </joint>

  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/>
    <child link="panda_link3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>

  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/>
    <child link="panda_link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" effort="87" velocity="2.175"/>
  </joint>

  <joint name="panda_joint5" type="revolute">
    <parent link="panda_link4"/>
    <child link="panda_link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>

  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/>
    <child link="panda_link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" effort="12" velocity="2.61"/>
  </joint>

  <joint name="panda_joint7" type="revolute">
    <parent link="panda_link6"/>
    <child link="panda_link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>

  <joint name="panda_joint8" type="fixed">
    <parent link="panda_link7"/>
    <child link="panda_link8"/>
    <origin xyz="0 0 0.107"/>
  </joint>

  <joint name="panda_hand_joint" type="fixed">
    <parent link="panda_link8"/>
    <child link="panda_hand"/>
    <origin xyz="0 0 0" rpy="0 0 -0.7853981633974483"/>
  </joint>

  <joint name="panda_finger_joint1" type="prismatic">
    <parent link="panda_hand"/>
    <child link="panda_leftfinger"/>
    <origin xyz="0 0 0.0584"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.2"/>
  </joint>

  <joint name="panda_finger_joint2" type="prismatic">
    <parent link="panda_hand"/>
    <child link="panda_rightfinger"/>
    <origin xyz="0 0 0.0584"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.2"/>
  </joint>

  <joint name="tool_joint" type="fixed">
    <parent link="panda_hand"/>
    <child link="tool"/>
    <origin xyz="0 0 0.1034"/>
  </joint>
</robot>
