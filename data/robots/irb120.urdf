<?xml version="1.0"?>
<!-- ABB IRB 120-3/0.58 as a URDF, written for pointcal in the style of the
     ROS-Industrial support package (links base_link, link_1..link_6, flange,
     tool0; joint axes z, y, y, x, y, x). The numbers are ABB's, from the
     product specification 3HAC035960-001: 290 mm base height, 270 mm upper
     arm, 70 mm elbow offset, 302 mm forearm, 72 mm to the flange; joint
     ranges +-165, +-110, -90..+70, +-160, +-120, +-400 degrees. tool0 is
     ABB's tool0 (z out of the flange, x along base -z at q = 0), the same
     frame as data/robots/irb120.yaml's flange. No geometry: kinematics only. -->
<robot name="abb_irb120">
  <link name="base_link"/>
  <link name="base"/>
  <link name="link_1"/>
  <link name="link_2"/>
  <link name="link_3"/>
  <link name="link_4"/>
  <link name="link_5"/>
  <link name="link_6"/>
  <link name="flange"/>
  <link name="tool0"/>
  <joint name="base_link-base" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="base"/>
  </joint>
  <joint name="joint_1" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/>
    <child link="link_1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8797932657906435" upper="2.8797932657906435" effort="0" velocity="4.363"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <origin xyz="0 0 0.29" rpy="0 0 0"/>
    <parent link="link_1"/>
    <child link="link_2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.9198621771937625" upper="1.9198621771937625" effort="0" velocity="4.363"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <origin xyz="0 0 0.27" rpy="0 0 0"/>
    <parent link="link_2"/>
    <child link="link_3"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.2217304763960306" effort="0" velocity="4.363"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <origin xyz="0 0 0.07" rpy="0 0 0"/>
    <parent link="link_3"/>
    <child link="link_4"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.792526803190927" upper="2.792526803190927" effort="0" velocity="5.585"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <origin xyz="0.302 0 0" rpy="0 0 0"/>
    <parent link="link_4"/>
    <child link="link_5"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" effort="0" velocity="5.585"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <origin xyz="0.072 0 0" rpy="0 0 0"/>
    <parent link="link_5"/>
    <child link="link_6"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6.981317007977318" upper="6.981317007977318" effort="0" velocity="7.33"/>
  </joint>
  <joint name="joint_6-flange" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="link_6"/>
    <child link="flange"/>
  </joint>
  <joint name="flange-tool0" type="fixed">
    <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
    <parent link="flange"/>
    <child link="tool0"/>
  </joint>
</robot>
