<?xml version="1.0"?>
<!--
  pcnav's differential-drive robot (MODEL.md section 8). Units: metres, kilograms.

  The base frame sits on the wheel axle, midway between the wheels, at axle height
  (0.02 m above the floor); x points forward, y to the left, z up. Everything lies
  inside the chassis cylinder of radius 0.045 m, so the robot is a disc and turning
  in place sweeps no new floor. The action mask reserves a body of radius 0.05 m
  ([robot] body_radius, 5 mm of skin) and casts its rays over +-0.07 m (body_radius +
  margin), so the robot keeps 25 mm of sideways clearance for the small heading slips
  of real wheels, which odometry cannot see.

  chassis  cylinder r 0.045, height 0.04, 0.005-0.045 m above the floor, 0.40 kg,
           centre of mass 0.015 m ahead of the axle (towards the caster) so that the
           robot rests on its caster and does not tip back when it accelerates
  wheels   two wheels r 0.02 (drawn 0.01 wide), 0.03 kg each, centres at y = +-0.025
           (axle length 0.05 m), continuous joints about y, friction 2.0 (grippy rubber:
           with less the wheels slip when turning and odometry drifts). They collide
           as spheres of radius 0.02 (reaching 0.045 m sideways), so each touches the
           floor at one point and the track width is exact (a flat cylinder touches at
           either rim, and odometry errs).
  caster   one sphere r 0.01, 0.01 kg, fixed 0.035 m ahead of the axle, passive and
           frictionless (lateral, rolling and spinning friction 0)
  total    0.47 kg
-->
<robot name="pcnav_diffdrive">
  <link name="chassis">
    <inertial>
      <origin xyz="0.015 0 0.005"/>
      <mass value="0.40"/>
      <!-- solid cylinder: ixx = iyy = m (3 r^2 + h^2) / 12, izz = m r^2 / 2 -->
      <inertia ixx="2.56e-4" ixy="0" ixz="0" iyy="2.56e-4" iyz="0" izz="4.05e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.005"/>
      <geometry><cylinder radius="0.045" length="0.04"/></geometry>
      <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.005"/>
      <geometry><cylinder radius="0.045" length="0.04"/></geometry>
    </collision>
  </link>

  <link name="left_wheel">
    <contact><lateral_friction value="2.0"/></contact>
    <inertial>
      <mass value="0.03"/>
      <!-- solid disc about its axle: m r^2 / 2; across: m (3 r^2 + w^2) / 12 -->
      <inertia ixx="3.25e-6" ixy="0" ixz="0" iyy="6.0e-6" iyz="0" izz="3.25e-6"/>
    </inertial>
    <visual>
      <origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.02" length="0.01"/></geometry>
      <material name="black"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
    <collision>
      <!-- a sphere touches the floor at one point below the axle: an exact track width -->
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
  </link>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="chassis"/>
    <child link="left_wheel"/>
    <origin xyz="0 0.025 0"/>
    <axis xyz="0 1 0"/>
  </joint>

  <link name="right_wheel">
    <contact><lateral_friction value="2.0"/></contact>
    <inertial>
      <mass value="0.03"/>
      <inertia ixx="3.25e-6" ixy="0" ixz="0" iyy="6.0e-6" iyz="0" izz="3.25e-6"/>
    </inertial>
    <visual>
      <origin rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.02" length="0.01"/></geometry>
      <material name="black"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
    <collision>
      <!-- a sphere touches the floor at one point below the axle: an exact track width -->
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
  </link>
  <joint name="right_wheel_joint" type="continuous">
    <parent link="chassis"/>
    <child link="right_wheel"/>
    <origin xyz="0 -0.025 0"/>
    <axis xyz="0 1 0"/>
  </joint>

  <link name="caster">
    <contact>
      <lateral_friction value="0"/>
      <rolling_friction value="0"/>
      <spinning_friction value="0"/>
    </contact>
    <inertial>
      <mass value="0.01"/>
      <!-- solid sphere: 2 m r^2 / 5 -->
      <inertia ixx="4.0e-7" ixy="0" ixz="0" iyy="4.0e-7" iyz="0" izz="4.0e-7"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.01"/></geometry>
      <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>
    </visual>
    <collision>
      <geometry><sphere radius="0.01"/></geometry>
    </collision>
  </link>
  <joint name="caster_joint" type="fixed">
    <parent link="chassis"/>
    <child link="caster"/>
    <origin xyz="0.035 0 -0.01"/>
  </joint>
  <!-- scanner: a 2D range scanner (a small lidar) on top of the chassis, above the axle,
       its beams 0.055 m above the floor. A frame only: PyBullet ignores <sensor>, pcnav
       reads its origin (pcnav.config.bundled); beams, range and noise are [scanner]
       settings. -->
  <sensor name="scanner" type="ray">
    <parent link="chassis"/>
    <origin xyz="0 0 0.035" rpy="0 0 0"/>
  </sensor>
</robot>
