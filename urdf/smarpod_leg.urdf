<?xml version="1.0"?>
<!--
  One leg of the SmarAct SmarPod 115.25: radial actuator, tangential actuator,
  inclined passive slide, rotule (P-P-P-S, the first two P actuated).

  Leg frame L (the root link `leg_mount`): x along the leg's radial unit vector r
  (outward), z up, y = z x r. In L the conventions' unit vectors are
    r = ( 1, 0, 0)                      radial actuator axis
    t = ( 0,-1, 0)                      tangential actuator axis (r turned -90 deg about z)
    u = (-cos(alpha), 0, sin(alpha))    passive slide axis, alpha = 30 deg
  so every joint value is a displacement from home along r, t, u (q = 0 at home).

  This file owns the leg's kinematic chain: the joint axes (so alpha) and the
  actuators' travels. The assembly (leg azimuths, rotule circumradius e, home
  height h_E of the platform centre) and every size (the shapes drawn and checked
  for collisions, the passive slide's travel, the rotule tilt limit) live in the
  geometry TOML (its [assembly] and [dimensions]); the loader places this leg so
  that its `rotule` frame at q = 0 lands on the platform's rotule point, and the
  shapes from that point, so nothing geometric is written twice: the joint origins
  below only place the frames (other values give the same robot). A link may not
  have <visual> or <collision> elements, the passive joint no lower/upper.

  Sources:
    alpha = 30 deg ........ thesis SA-IGM (chapter 3): cot(alpha) = sqrt(3), 1/sin(alpha) = 2
    radial, tangential .... SLC-1720-S datasheet (thesis Table 2.3): 12 mm travel, home at
                            mid-travel, so +-6 mm
    masses, inertias ...... plausible values, nothing kinematic
  Units: metres, radians, kilograms (URDF).
-->
<robot name="smarpod_leg">

  <!-- Radial stage stator, fixed to the base. -->
  <link name="leg_mount">
    <inertial>
      <origin xyz="0 0 0.002" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="3.0e-7" ixy="0" ixz="0" iyy="5.0e-7" iyz="0" izz="7.5e-7"/>
    </inertial>
  </link>

  <!-- Radial actuator: axis r, travel +-6 mm (SLC-1720-S). -->
  <joint name="radial" type="prismatic">
    <parent link="leg_mount"/>
    <child link="radial_carriage"/>
    <origin xyz="0 0 0.004" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.006" upper="0.006" effort="3.0" velocity="0.013"/>
  </joint>

  <!-- Radial slider carrying the tangential stage's stator, turned 90 deg. -->
  <link name="radial_carriage">
    <inertial>
      <origin xyz="0 0 0.00425" rpy="0 0 0"/>
      <mass value="0.018"/>
      <inertia ixx="9.0e-7" ixy="0" ixz="0" iyy="9.0e-7" iyz="0" izz="1.2e-6"/>
    </inertial>
  </link>

  <!-- Tangential actuator: axis t = -y_L, travel +-6 mm (SLC-1720-S). -->
  <joint name="tangential" type="prismatic">
    <parent link="radial_carriage"/>
    <child link="tangential_carriage"/>
    <origin xyz="0 0 0.0085" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.006" upper="0.006" effort="3.0" velocity="0.013"/>
  </joint>

  <!-- Tangential slider carrying the inclined rail of the passive slide. -->
  <link name="tangential_carriage">
    <inertial>
      <origin xyz="-0.002 0 0.003" rpy="0 0 0"/>
      <mass value="0.010"/>
      <inertia ixx="4.0e-7" ixy="0" ixz="0" iyy="3.0e-7" iyz="0" izz="6.0e-7"/>
    </inertial>
  </link>

  <!-- Passive slide: axis u = (-cos 30 deg, 0, sin 30 deg); its travel is the geometry file's
       dimensions.passive_travel (no lower/upper here: one place for it). -->
  <joint name="passive" type="prismatic">
    <parent link="tangential_carriage"/>
    <child link="slide_carriage"/>
    <origin xyz="-0.0085 0 0.001" rpy="0 0 0"/>
    <axis xyz="-0.8660254037844386 0 0.5"/>
    <limit effort="0.0" velocity="1.0"/>
  </joint>

  <!-- Slide carriage, carrying the rotule's ball on its neck. -->
  <link name="slide_carriage">
    <inertial>
      <origin xyz="-0.00275 0 0.0016" rpy="0 0 0"/>
      <mass value="0.002"/>
      <inertia ixx="1.0e-8" ixy="0" ixz="0" iyy="1.0e-8" iyz="0" izz="1.0e-8"/>
    </inertial>
  </link>

  <!-- Rotule centre: a frame (Pinocchio turns the fixed joint into frames). -->
  <joint name="rotule_mount" type="fixed">
    <parent link="slide_carriage"/>
    <child link="rotule"/>
    <origin xyz="-0.0055 0 0.0032" rpy="0 0 0"/>
  </joint>

  <link name="rotule">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.0005"/>
      <inertia ixx="5.0e-10" ixy="0" ixz="0" iyy="5.0e-10" iyz="0" izz="5.0e-10"/>
    </inertial>
  </link>

</robot>
