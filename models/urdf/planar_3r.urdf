<?xml version="1.0"?>
<!-- A planar 3R arm moving in the x-z plane: three revolute joints about +y, links along the
     local +x axis (the arm lies along +x at q = 0).  Link lengths 0.45 / 0.40 / 0.10 m (shoulder,
     elbow, wrist-to-contact), masses 4.0 / 3.0 / 1.0 kg; each link's inertia is that of a solid
     cylinder of radius 0.03 m centred at the link's mid-point.  The "contact" frame is at the end of
     the third link; its world rotation is R_y(q1 + q2 + q3).  Sized so that two arms with bases
     1 m apart reach the planar example's contact poses (docs/examples.md, 'Planar example') with the elbows
     well bent (no singularity). -->
<robot name="planar_3r">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.005"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159265359" upper="3.14159265359" velocity="3.0" effort="150.0"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.225 0 0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0018" ixy="0" ixz="0" iyy="0.0684" iyz="0" izz="0.0684"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.45 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159265359" upper="3.14159265359" velocity="3.0" effort="100.0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.00135" ixy="0" ixz="0" iyy="0.040675" iyz="0" izz="0.040675"/>
    </inertial>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159265359" upper="3.14159265359" velocity="3.0" effort="40.0"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00045" ixy="0" ixz="0" iyy="0.00105833" iyz="0" izz="0.00105833"/>
    </inertial>
  </link>
  <joint name="contact_joint" type="fixed">
    <parent link="link3"/>
    <child link="contact"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
  </joint>
  <link name="contact"/>
</robot>
