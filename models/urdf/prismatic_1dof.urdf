<?xml version="1.0"?>
<!-- One vertical prismatic joint: the manipulator of the book example (Zivanovic & Vukobratovic,
     section 5.4.5, eqs. (262)-(263)).  The joint axis is +z and the joint sits at the base origin,
     so with the base at the world origin the joint position q equals the z coordinate of the
     "contact" frame.  The moving link has mass m = 12.5 kg (m1 = m2, docs/examples.md, 'Book example'), so
     tau = m (q'' + g) + F, with F the force the tool applies to the environment along +z. -->
<robot name="prismatic_1dof">
  <link name="base">
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="base"/>
    <child link="carriage"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.0" upper="1.0" velocity="2.0" effort="2000.0"/>
  </joint>
  <!-- The carriage's mass centre is on the joint axis; its inertia is that of a 0.1 m cube. -->
  <link name="carriage">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="12.5"/>
      <inertia ixx="0.0208333" ixy="0" ixz="0" iyy="0.0208333" iyz="0" izz="0.0208333"/>
    </inertial>
  </link>
  <joint name="contact_joint" type="fixed">
    <parent link="carriage"/>
    <child link="contact"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="contact"/>
</robot>
