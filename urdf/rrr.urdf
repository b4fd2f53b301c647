<?xml version="1.0"?>
<!-- RRR arm: x1 revolute about the vertical (base yaw), x2 revolute shoulder and x3
     revolute elbow, both about the horizontal axis -y (positive angles lift the arm);
     h = 0.4 (shoulder height), a2 = 0.8 (upper arm), a3 = 0.6 (forearm).  Tool position in
     the base frame: (r cos x1, r sin x1, h + a2 sin x2 + a3 sin(x2 + x3)) with
     r = a2 cos x2 + a3 cos(x2 + x3).  The shoulder housing is a mesh (meshes/, resolved
     relative to this file); the other links are primitives.  Joint limits are wide and not
     enforced by the solver. -->
<robot name="rrr">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="green"><color rgba="0.2 0.65 0.35 1"/></material>
  <material name="purple"><color rgba="0.55 0.3 0.75 1"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.15 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.04"/>
      <geometry><cylinder radius="0.1" length="0.08"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <link name="turret">
    <visual>
      <origin xyz="0 0 0.2"/>
      <geometry><cylinder radius="0.05" length="0.4"/></geometry>
      <material name="grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.4" rpy="1.5707963267948966 0 0"/>
      <geometry><mesh filename="meshes/rrr_shoulder.stl"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <link name="upper_arm">
    <visual>
      <origin xyz="0.4 0 0"/>
      <geometry><box size="0.8 0.07 0.07"/></geometry>
      <material name="green"/>
    </visual>
    <visual>
      <origin xyz="0.8 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <link name="forearm">
    <visual>
      <origin xyz="0.3 0 0"/>
      <geometry><box size="0.6 0.05 0.05"/></geometry>
      <material name="purple"/>
    </visual>
  </link>

  <link name="tool">
    <visual>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="orange"/>
    </visual>
  </link>

  <joint name="yaw" type="revolute">
    <parent link="base_link"/>
    <child link="turret"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-100" upper="100" effort="10" velocity="10"/>
  </joint>

  <joint name="shoulder" type="revolute">
    <parent link="turret"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.4"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-100" upper="100" effort="10" velocity="10"/>
  </joint>

  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.8 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-100" upper="100" effort="10" velocity="10"/>
  </joint>

  <joint name="tool_joint" type="fixed">
    <parent link="forearm"/>
    <child link="tool"/>
    <origin xyz="0.6 0 0"/>
  </joint>
</robot>
