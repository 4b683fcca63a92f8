<?xml version="1.0"?>
<!-- Planar humanoid "Box Atlas" (Deits 2019, thesis 5.2.1, Fig. 5-1).
     Parameters of the original (LearningMPC.jl box_atlas.urdf), rewritten with world-aligned
     frames: planar floating base q = [y, z, theta] (three joints through massless links, limits
     +-10 and velocity 1000 as the original set them); pelvis 1.0 kg, COM 0.3 m above the base
     origin, rotational inertia 0.039 about x; arms: shoulders at y = -+0.3, z = 0.45, revolute
     [0, 1.6708] rad then prismatic [0.4, 0.8] m, effort 2 each, hand 0.05 kg with its COM 0.2 m
     back toward the shoulder; legs: hips at y = -+0.11, revolute [-0.05, 0.785398] rad (effort 10)
     then prismatic [0.475, 0.95] m (effort 20), foot 0.2 kg with its COM 0.2375 m up the leg.
     Limbs point down at zero rotation; positive rotation swings a limb outward (left = +y).
     Floor z = 0, wall y = +1, mu = 1.0. Motion in the world y-z plane.
     The environment (plane, surfaces, contact points) is in contactmip/data/models/*.toml. -->
<robot name="box_atlas">

  <link name="world"/>
  <link name="base_y_link"/>
  <joint name="base_y" type="prismatic">
    <parent link="world"/>
    <child link="base_y_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-10" upper="10" effort="0" velocity="1000"/>
  </joint>
  <link name="base_z_link"/>
  <joint name="base_z" type="prismatic">
    <parent link="base_y_link"/>
    <child link="base_z_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-10" upper="10" effort="0" velocity="1000"/>
  </joint>
  <link name="pelvis">
    <inertial>
      <mass value="1.0"/>
      <origin xyz="0 0 0.3"/>
      <inertia ixx="0.039" ixy="0" ixz="0" iyy="0.025" iyz="0" izz="0.015"/>
    </inertial>
  </link>
  <joint name="base_theta" type="revolute">
    <parent link="base_z_link"/>
    <child link="pelvis"/>
    <axis xyz="1 0 0"/>
    <limit lower="-10" upper="10" effort="0" velocity="1000"/>
  </joint>

  <link name="r_arm_upper"/>
  <joint name="r_arm_rotation" type="revolute">
    <parent link="pelvis"/>
    <child link="r_arm_upper"/>
    <origin xyz="0 -0.3 0.45"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0.0" upper="1.6708" effort="2" velocity="100"/>
  </joint>
  <link name="r_hand">
    <inertial>
      <mass value="0.05"/>
      <origin xyz="0 0 0.2"/>
      <inertia ixx="0.0039" ixy="0" ixz="0" iyy="0.0025" iyz="0" izz="0.0015"/>
    </inertial>
  </link>
  <joint name="r_arm_extension" type="prismatic">
    <parent link="r_arm_upper"/>
    <child link="r_hand"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0.4" upper="0.8" effort="2" velocity="100"/>
  </joint>

  <link name="l_arm_upper"/>
  <joint name="l_arm_rotation" type="revolute">
    <parent link="pelvis"/>
    <child link="l_arm_upper"/>
    <origin xyz="0 0.3 0.45"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.0" upper="1.6708" effort="2" velocity="100"/>
  </joint>
  <link name="l_hand">
    <inertial>
      <mass value="0.05"/>
      <origin xyz="0 0 0.2"/>
      <inertia ixx="0.0039" ixy="0" ixz="0" iyy="0.0025" iyz="0" izz="0.0015"/>
    </inertial>
  </link>
  <joint name="l_arm_extension" type="prismatic">
    <parent link="l_arm_upper"/>
    <child link="l_hand"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0.4" upper="0.8" effort="2" velocity="100"/>
  </joint>

  <link name="r_leg_upper"/>
  <joint name="r_leg_rotation" type="revolute">
    <parent link="pelvis"/>
    <child link="r_leg_upper"/>
    <origin xyz="0 -0.11 0.0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-0.05" upper="0.785398" effort="10" velocity="100"/>
  </joint>
  <link name="r_foot">
    <inertial>
      <mass value="0.2"/>
      <origin xyz="0 0 0.2375"/>
      <inertia ixx="0.008" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.0033"/>
    </inertial>
  </link>
  <joint name="r_leg_extension" type="prismatic">
    <parent link="r_leg_upper"/>
    <child link="r_foot"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0.475" upper="0.95" effort="20" velocity="100"/>
  </joint>

  <link name="l_leg_upper"/>
  <joint name="l_leg_rotation" type="revolute">
    <parent link="pelvis"/>
    <child link="l_leg_upper"/>
    <origin xyz="0 0.11 0.0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.05" upper="0.785398" effort="10" velocity="100"/>
  </joint>
  <link name="l_foot">
    <inertial>
      <mass value="0.2"/>
      <origin xyz="0 0 0.2375"/>
      <inertia ixx="0.008" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.0033"/>
    </inertial>
  </link>
  <joint name="l_leg_extension" type="prismatic">
    <parent link="l_leg_upper"/>
    <child link="l_foot"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0.475" upper="0.95" effort="20" velocity="100"/>
  </joint>
</robot>
