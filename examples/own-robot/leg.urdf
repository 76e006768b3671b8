<?xml version="1.0"?>
<!-- A small leg-and-torso robot (30 kg) for the "your own robot" tutorial of the uneven documentation.
     Rooted at the torso, as a humanoid's URDF is at its pelvis: uneven import-urdf walks the chain
     from the contact frame `sole` up to the torso (against the parent -> child direction) and keeps
     ankle, knee and hip, which all turn about y (normal to the sagittal x-z plane).
     Units: SI (m, kg, kg m^2, rad, N m). Made up for the tutorial, not a real robot. -->
<robot name="leg3">
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.3"/>
      <mass value="20.0"/>
      <inertia ixx="0.65" ixy="0" ixz="0" iyy="0.65" iyz="0" izz="0.1"/>
    </inertial>
  </link>
  <joint name="hip" type="revolute">
    <parent link="torso"/>
    <child link="thigh"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="120" velocity="8"/>
  </joint>
  <link name="thigh">
    <inertial>
      <origin xyz="0 0 -0.2"/>
      <mass value="6.0"/>
      <inertia ixx="0.085" ixy="0" ixz="0" iyy="0.085" iyz="0" izz="0.01"/>
    </inertial>
  </link>
  <joint name="knee" type="revolute">
    <parent link="thigh"/>
    <child link="shank"/>
    <origin xyz="0 0 -0.4"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.1" upper="2.3" effort="120" velocity="8"/>
  </joint>
  <link name="shank">
    <inertial>
      <origin xyz="0 0 -0.2"/>
      <mass value="3.0"/>
      <inertia ixx="0.042" ixy="0" ixz="0" iyy="0.042" iyz="0" izz="0.004"/>
    </inertial>
  </link>
  <joint name="ankle" type="revolute">
    <parent link="shank"/>
    <child link="foot"/>
    <origin xyz="0 0 -0.4"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.8" upper="0.8" effort="80" velocity="8"/>
  </joint>
  <link name="foot">
    <inertial>
      <origin xyz="0.03 0 -0.05"/>
      <mass value="1.0"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/>
    </inertial>
  </link>
  <joint name="sole_fixed" type="fixed">
    <parent link="foot"/>
    <child link="sole"/>
    <origin xyz="0 0 -0.08"/>
  </joint>
  <link name="sole"/>
</robot>
