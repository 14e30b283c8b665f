<?xml version="1.0"?>
<!-- GraspLab three-finger underactuated hand (seed 000 §3.4): a palm disc and three
     fingers 120 deg apart, each a proximal and a distal link on parallel revolute
     joints. Frame: the flange face at z = 0, +z the approach; the palm bottom at
     z = 0.02; the grasp frame origin (the contacts' centre, FORMATS.md) at z = 0.095.
     Joint angles close the fingers inwards when positive (open: -0.35 rad). -->
<robot name="grasplab_three_finger_hand">
  <material name="grey"><color rgba="0.55 0.55 0.6 1"/></material>
  <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material>
  <link name="palm">
    <inertial><origin xyz="0 0 0.01"/><mass value="0.5"/><inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0005"/></inertial>
    <visual><origin xyz="0 0 0.01"/><geometry><cylinder radius="0.045" length="0.02"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.01"/><geometry><cylinder radius="0.045" length="0.02"/></geometry></collision>
  </link>
  <link name="finger0_proximal">
    <inertial><origin xyz="0 0 0.025"/><mass value="0.03"/><inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.000002"/></inertial>
    <visual><origin xyz="0 0 0.025"/><geometry><box size="0.016 0.016 0.05"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0.025"/><geometry><box size="0.016 0.016 0.05"/></geometry></collision>
  </link>
  <joint name="finger0_proximal_joint" type="revolute">
    <parent link="palm"/><child link="finger0_proximal"/>
    <origin xyz="0.035000 0.000000 0.02" rpy="0 0 0.000000"/><axis xyz="0 -1 0"/>
    <limit lower="-0.4" upper="1.4" effort="5" velocity="3"/>
  </joint>
  <link name="finger0_distal">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.03"/><inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.000002"/></inertial>
    <visual><origin xyz="0 0 0.02"/><geometry><box size="0.016 0.016 0.04"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0.02"/><geometry><box size="0.016 0.016 0.04"/></geometry></collision>
  </link>
  <joint name="finger0_distal_joint" type="revolute">
    <parent link="finger0_proximal"/><child link="finger0_distal"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="1.4" effort="5" velocity="3"/>
  </joint>
  <link name="finger1_proximal">
    <inertial><origin xyz="0 0 0.025"/><mass value="0.03"/><inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.000002"/></inertial>
    <visual><origin xyz="0 0 0.025"/><geometry><box size="0.016 0.016 0.05"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0.025"/><geometry><box size="0.016 0.016 0.05"/></geometry></collision>
  </link>
  <joint name="finger1_proximal_joint" type="revolute">
    <parent link="palm"/><child link="finger1_proximal"/>
    <origin xyz="-0.017500 0.030311 0.02" rpy="0 0 2.094395"/><axis xyz="0 -1 0"/>
    <limit lower="-0.4" upper="1.4" effort="5" velocity="3"/>
  </joint>
  <link name="finger1_distal">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.03"/><inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.000002"/></inertial>
    <visual><origin xyz="0 0 0.02"/><geometry><box size="0.016 0.016 0.04"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0.02"/><geometry><box size="0.016 0.016 0.04"/></geometry></collision>
  </link>
  <joint name="finger1_distal_joint" type="revolute">
    <parent link="finger1_proximal"/><child link="finger1_distal"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="1.4" effort="5" velocity="3"/>
  </joint>
  <link name="finger2_proximal">
    <inertial><origin xyz="0 0 0.025"/><mass value="0.03"/><inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.000002"/></inertial>
    <visual><origin xyz="0 0 0.025"/><geometry><box size="0.016 0.016 0.05"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0.025"/><geometry><box size="0.016 0.016 0.05"/></geometry></collision>
  </link>
  <joint name="finger2_proximal_joint" type="revolute">
    <parent link="palm"/><child link="finger2_proximal"/>
    <origin xyz="-0.017500 -0.030311 0.02" rpy="0 0 4.188790"/><axis xyz="0 -1 0"/>
    <limit lower="-0.4" upper="1.4" effort="5" velocity="3"/>
  </joint>
  <link name="finger2_distal">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.03"/><inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.000002"/></inertial>
    <visual><origin xyz="0 0 0.02"/><geometry><box size="0.016 0.016 0.04"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0.02"/><geometry><box size="0.016 0.016 0.04"/></geometry></collision>
  </link>
  <joint name="finger2_distal_joint" type="revolute">
    <parent link="finger2_proximal"/><child link="finger2_distal"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="1.4" effort="5" velocity="3"/>
  </joint>
</robot>
