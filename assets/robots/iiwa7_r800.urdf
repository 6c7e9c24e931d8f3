<?xml version="1.0"?>
<!--
  KUKA LBR iiwa 7 R800, written for proprio from published figures (see docs/robot-model.md):
  joint origins, axes and link inertials from the lbr-stack iiwa 7 description (Apache-2.0),
  position and velocity limits as KUKA specifies them, effort limits from KUKA's per-axis maximum
  torques (176, 176, 110, 110, 110, 40, 40 N·m). Collision geometry is a set of primitives fitted to
  the collision meshes (a box, six capsules and a cylinder), each conservative by 1.4-2.7x in volume.

  Conventions: every joint origin has rpy = 0, so at q = 0 all link frames are parallel to the
  base frame and the arm points straight up along +z. Units are SI (m, kg, kg·m², rad, N·m).

  <capsule radius length> is a proprio extension (also read by urdf-rs and Gazebo): a cylinder of
  the given length along the local z axis of its origin, capped by hemispheres of the same radius.
-->
<robot name="iiwa7_r800">
  <link name="iiwa_link_0">
    <inertial>
      <origin xyz="-0.012857 0 0.069964" rpy="0 0 0"/>
      <mass value="4.855658"/>
      <inertia ixx="0.017839" ixy="0" ixz="0.000781" iyy="0.022294" iyz="0" izz="0.021334"/>
    </inertial>
    <collision>
      <origin xyz="-0.0046 0 0.07875" rpy="0 0 0"/>
      <geometry><box size="0.217 0.208 0.1575"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_A1" type="revolute">
    <parent link="iiwa_link_0"/>
    <child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1475" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" effort="176" velocity="1.710423"/>
  </joint>

  <link name="iiwa_link_1">
    <inertial>
      <origin xyz="0 -0.034819 0.123299" rpy="0 0 0"/>
      <mass value="3.394011"/>
      <inertia ixx="0.021383" ixy="0" ixz="0" iyy="0.020403" iyz="0.003797" izz="0.007563"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.02 0.1215" rpy="0.272749 0 0"/>
      <geometry><capsule radius="0.08" length="0.148489"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_A2" type="revolute">
    <parent link="iiwa_link_1"/>
    <child link="iiwa_link_2"/>
    <origin xyz="0 -0.0105 0.1925" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" effort="176" velocity="1.710423"/>
  </joint>

  <link name="iiwa_link_2">
    <inertial>
      <origin xyz="0 0.039793 0.086944" rpy="0 0 0"/>
      <mass value="4.031991"/>
      <inertia ixx="0.031697" ixy="0" ixz="0" iyy="0.03008" iyz="0.005889" izz="0.009666"/>
    </inertial>
    <collision>
      <origin xyz="0 0.03025 0.0715" rpy="0.269504 0 0"/>
      <geometry><capsule radius="0.08" length="0.148355"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_A3" type="revolute">
    <parent link="iiwa_link_2"/>
    <child link="iiwa_link_3"/>
    <origin xyz="0 0.0105 0.2075" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" effort="110" velocity="1.745329"/>
  </joint>

  <link name="iiwa_link_3">
    <inertial>
      <origin xyz="0 0.034819 0.123299" rpy="0 0 0"/>
      <mass value="3.394011"/>
      <inertia ixx="0.021383" ixy="0" ixz="0" iyy="0.020403" iyz="-0.003797" izz="0.007563"/>
    </inertial>
    <collision>
      <origin xyz="0 0.02 0.1055" rpy="-0.222255 0 0"/>
      <geometry><capsule radius="0.079" length="0.181463"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_A4" type="revolute">
    <parent link="iiwa_link_3"/>
    <child link="iiwa_link_4"/>
    <origin xyz="0 0.0105 0.1925" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.094395" upper="2.094395" effort="110" velocity="2.268928"/>
  </joint>

  <link name="iiwa_link_4">
    <inertial>
      <origin xyz="0 -0.039793 0.086944" rpy="0 0 0"/>
      <mass value="4.031989"/>
      <inertia ixx="0.031695" ixy="0" ixz="0" iyy="0.030079" iyz="-0.005889" izz="0.009665"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.03025 0.0715" rpy="-0.269504 0 0"/>
      <geometry><capsule radius="0.08" length="0.148355"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_A5" type="revolute">
    <parent link="iiwa_link_4"/>
    <child link="iiwa_link_5"/>
    <origin xyz="0 -0.0105 0.2075" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967060" upper="2.967060" effort="110" velocity="2.443461"/>
  </joint>

  <link name="iiwa_link_5">
    <inertial>
      <origin xyz="0 -0.029824 0.076267" rpy="0 0 0"/>
      <mass value="1.529239"/>
      <inertia ixx="0.008485" ixy="0" ixz="0" iyy="0.007136" iyz="0.002806" izz="0.003848"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.027 0.0875" rpy="0.299302 0 0"/>
      <geometry><capsule radius="0.072" length="0.183142"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_A6" type="revolute">
    <parent link="iiwa_link_5"/>
    <child link="iiwa_link_6"/>
    <origin xyz="0 -0.0707 0.1925" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" effort="40" velocity="3.141593"/>
  </joint>

  <link name="iiwa_link_6">
    <inertial>
      <origin xyz="0 0.07102 0.00495" rpy="0 0 0"/>
      <mass value="2.403626"/>
      <inertia ixx="0.007067" ixy="0" ixz="0" iyy="0.006804" iyz="0.000311" izz="0.004629"/>
    </inertial>
    <collision>
      <origin xyz="0 0.0707 0.005" rpy="0 0 0"/>
      <geometry><capsule radius="0.077" length="0.05"/></geometry>
    </collision>
  </link>

  <joint name="iiwa_A7" type="revolute">
    <parent link="iiwa_link_6"/>
    <child link="iiwa_link_7"/>
    <origin xyz="0 0.0707 0.091" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.054326" upper="3.054326" effort="40" velocity="3.141593"/>
  </joint>

  <link name="iiwa_link_7">
    <inertial>
      <origin xyz="0.000003 -0.000002 0.013782" rpy="0 0 0"/>
      <mass value="0.259474"/>
      <inertia ixx="0.000171" ixy="0" ixz="0" iyy="0.000171" iyz="0" izz="0.000299"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.013" rpy="0 0 0"/>
      <geometry><cylinder radius="0.052" length="0.045"/></geometry>
    </collision>
  </link>

  <!-- The bare flange: the parent frame of any tool. -->
  <joint name="iiwa_joint_ee" type="fixed">
    <parent link="iiwa_link_7"/>
    <child link="iiwa_link_ee"/>
    <origin xyz="0 0 0.035" rpy="0 0 0"/>
  </joint>

  <link name="iiwa_link_ee"/>
</robot>
