<?xml version="1.0"?>
<!-- The RTR arm of urdf/rtr.urdf with collision geometry equal to its visuals (whole-body
     collisions, docs/design.md §1.11).
     RTR arm of the paper (Fig. 1): x1 revolute about the vertical, x2 prismatic vertical,
     x3 revolute elevation; l2 = 0.5, l3 = 1.  Tool position in the base frame:
     ((l2 + l3 cos x3) cos x1, (l2 + l3 cos x3) sin x1, x2 + l3 sin x3), as in eq. (18).
     Joint limits are wide and not enforced by the solver. -->
<robot name="rtr">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.15 1"/></material>
  <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.05"/>
      <geometry><cylinder radius="0.12" length="0.1"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.05"/>
      <geometry><cylinder radius="0.12" length="0.1"/></geometry>
    </collision>
  </link>

  <link name="column">
    <visual>
      <origin xyz="0 0 0.5"/>
      <geometry><cylinder radius="0.05" length="1.0"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.5"/>
      <geometry><cylinder radius="0.05" length="1.0"/></geometry>
    </collision>
  </link>

  <link name="slider">
    <visual>
      <origin xyz="0.25 0 0"/>
      <geometry><box size="0.5 0.08 0.08"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0.25 0 0"/>
      <geometry><box size="0.5 0.08 0.08"/></geometry>
    </collision>
  </link>

  <link name="forearm">
    <visual>
      <origin xyz="0.5 0 0"/>
      <geometry><box size="1.0 0.06 0.06"/></geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0.5 0 0"/>
      <geometry><box size="1.0 0.06 0.06"/></geometry>
    </collision>
  </link>

  <link name="tool">
    <visual>
      <geometry><sphere radius="0.05"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <geometry><sphere radius="0.05"/></geometry>
    </collision>
  </link>

  <joint name="x1" type="revolute">
    <parent link="base_link"/>
    <child link="column"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-100" upper="100" effort="10" velocity="10"/>
  </joint>

  <joint name="x2" type="prismatic">
    <parent link="column"/>
    <child link="slider"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-100" upper="100" effort="10" velocity="10"/>
  </joint>

  <joint name="x3" type="revolute">
    <parent link="slider"/>
    <child link="forearm"/>
    <origin xyz="0.5 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-100" upper="100" effort="10" velocity="10"/>
  </joint>

  <joint name="tool_joint" type="fixed">
    <parent link="forearm"/>
    <child link="tool"/>
    <origin xyz="1.0 0 0"/>
  </joint>
</robot>
