<?xml version="1.0"?>
<!-- GraspLab suction cup (seed 000 §3.3): a 20 mm cup (GripperSpec.suction_radius 10 mm)
     on a stem, on a flange the size of the Panda's (ISO 9409-1-50, 63 mm).
     Frame: the flange face at z = 0, +z the approach; the cup lip (the grasp frame
     origin, FORMATS.md) at z = 0.085. -->
<robot name="grasplab_suction_cup">
  <material name="grey"><color rgba="0.55 0.55 0.6 1"/></material>
  <material name="blue"><color rgba="0.15 0.35 0.8 1"/></material>
  <link name="cup">
    <inertial>
      <origin xyz="0 0 0.03"/>
      <mass value="0.4"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0002"/>
    </inertial>
    <visual><origin xyz="0 0 0.006"/><geometry><cylinder radius="0.0315" length="0.012"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 0.0435"/><geometry><cylinder radius="0.008" length="0.063"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0 0.08"/><geometry><cylinder radius="0.010" length="0.010"/></geometry><material name="blue"/></visual>
    <collision><origin xyz="0 0 0.006"/><geometry><cylinder radius="0.0315" length="0.012"/></geometry></collision>
    <collision><origin xyz="0 0 0.0435"/><geometry><cylinder radius="0.008" length="0.063"/></geometry></collision>
    <collision><origin xyz="0 0 0.08"/><geometry><cylinder radius="0.010" length="0.010"/></geometry></collision>
  </link>
</robot>
