<?xml version="1.0"?>
<!-- Cart-pole between two walls (Deits 2019, thesis 5.2.1, Fig. 5-2).
     Parameters of the original (LearningMPC.jl): cart 0.1 kg on a prismatic joint, |u| <= 20 N;
     pole 1.0 kg, COM 0.5 m above the pivot, inertia 0.0835 kg m^2 about its COM, length 1 m;
     walls at x = -1.5 and x = +1.5; only the pole tip touches the walls, mu = 0.5.
     Motion is in the world x-z plane; theta = 0 is upright, theta > 0 tips the pole toward +x.
     The pole joint is revolute with limits of +-pi so that Pinocchio keeps one coordinate for it;
     the model declares no joint-limit complementarity for the cart-pole (thesis: 7 modes).
     The environment (plane, surfaces, contact points) is in contactmip/data/models/*.toml. -->
<robot name="cartpole">

  <link name="world"/>

  <link name="cart">
    <inertial>
      <mass value="0.1"/>
      <origin xyz="0 0 0"/>
      <inertia ixx="0.0024" ixy="0" ixz="0" iyy="0.0024" iyz="0" izz="0.0042"/>
    </inertial>
  </link>
  <joint name="cart_slide" type="prismatic">
    <parent link="world"/>
    <child link="cart"/>
    <axis xyz="1 0 0"/>
    <limit lower="-15" upper="15" effort="20" velocity="50"/>
  </joint>

  <link name="pole">
    <inertial>
      <mass value="1.0"/>
      <origin xyz="0 0 0.5"/>
      <inertia ixx="0.0835" ixy="0" ixz="0" iyy="0.0835" iyz="0" izz="0.00042"/>
    </inertial>
  </link>
  <joint name="pole_pivot" type="revolute">
    <parent link="cart"/>
    <child link="pole"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="0" velocity="50"/>
  </joint>

  <link name="pole_tip"/>
  <joint name="pole_to_tip" type="fixed">
    <parent link="pole"/>
    <child link="pole_tip"/>
    <origin xyz="0 0 1.0"/>
  </joint>
</robot>
