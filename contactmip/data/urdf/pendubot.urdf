<?xml version="1.0"?>
<!-- A pendubot standing upright beside a wall (the third shipped contact model, an example of a
     user's own robot; its wall, contact point and cost are in ../models/pendubot.toml): a two-link
     arm with an actuated shoulder and a passive elbow, as in Spong and Block, "The Pendubot: a
     mechatronic system for control research and education", IEEE CDC 1995; the numbers here are
     ours. Shoulder fixed at the world origin, then an upper and a lower link of 1.0 kg and 1.0 m
     each, COM at mid-length, inertia m l^2 / 12 = 0.0833 kg m^2 about the COM; shoulder torque
     <= 40 N m, elbow unactuated. Motion in the world x-z plane; both angles 0 is upright, a
     positive angle tips a link toward +x. The shoulder's limits of +-pi only keep one
     coordinate per joint in Pinocchio; the elbow's +-2.5 rad are a real stop. -->
<robot name="pendubot">
  <link name="world"/>

  <link name="upper_link">
    <inertial>
      <mass value="1.0"/>
      <origin xyz="0 0 0.5"/>
      <inertia ixx="0.0833" ixy="0" ixz="0" iyy="0.0833" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="world"/>
    <child link="upper_link"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="40" velocity="20"/>
  </joint>

  <link name="lower_link">
    <inertial>
      <mass value="1.0"/>
      <origin xyz="0 0 0.5"/>
      <inertia ixx="0.0833" ixy="0" ixz="0" iyy="0.0833" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_link"/>
    <child link="lower_link"/>
    <origin xyz="0 0 1.0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="0" velocity="20"/>
  </joint>
</robot>
