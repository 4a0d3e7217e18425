<?xml version="1.0"?>
<!-- causal-probe reference arm (the reference scenario, docs/scenario.md, "The arm"): a 3-DOF
     azimuth-shoulder-elbow arm analogous to Curiosity's. z up; the base link sits on the
     ground under the azimuth axis. Angles: azimuth about +z; shoulder = elevation of the upper
     arm above horizontal (axis -y, so positive raises the arm); elbow = forearm relative to
     upper arm, 0 straight, negative folds it downwards. Each joint's effort is its servo torque
     limit (N m); the harness reads it from here. Inertias are those of uniform rods along the
     links and of the sphere. -->
<robot name="causal_probe_arm">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.4" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>

  <joint name="azimuth" type="revolute">
    <parent link="base_link"/>
    <child link="azimuth_housing"/>
    <origin xyz="0 0 0.80" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963" upper="1.5707963" effort="460" velocity="10"/>
  </joint>

  <!-- Red azimuth actuator: mass only, no collision shape (it sits against the rover body). -->
  <link name="azimuth_housing">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="6.0"/>
      <inertia ixx="0.0256" ixy="0" ixz="0" iyy="0.0256" iyz="0" izz="0.0256"/>
    </inertial>
  </link>

  <joint name="shoulder" type="revolute">
    <parent link="azimuth_housing"/>
    <child link="upper_arm"/>
    <origin xyz="0.20 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="2.6179939" effort="460" velocity="10"/>
  </joint>

  <!-- Green link: 1.00 m, 12 kg. -->
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.0128" ixy="0" ixz="0" iyy="1.0064" iyz="0" izz="1.0064"/>
    </inertial>
    <collision>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <geometry><box size="0.90 0.08 0.08"/></geometry>
    </collision>
  </link>

  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="1.00 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.1415927" upper="0" effort="240" velocity="10"/>
  </joint>

  <!-- Blue link: 0.80 m, 8 kg (a uniform rod), carrying the end effector: a sphere of radius
       0.05 m and 5 kg at its tip, whose centre is the point IK places. One link for both keeps
       the multibody at four links (a fixed-joint turret link would cost a fifth). Inertial:
       13 kg at x = (8 * 0.4 + 5 * 0.8) / 13 = 0.553846; Iyy = Izz = rod 8 (0.8^2 + 0.06^2) / 12
       + sphere 2/5 * 5 * 0.05^2, both shifted to that centre (parallel axes) = 0.926374. -->
  <link name="forearm">
    <inertial>
      <origin xyz="0.553846 0 0" rpy="0 0 0"/>
      <mass value="13.0"/>
      <inertia ixx="0.0098" ixy="0" ixz="0" iyy="0.926374" iyz="0" izz="0.926374"/>
    </inertial>
    <collision>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <geometry><box size="0.70 0.06 0.06"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.80 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
    </collision>
  </link>
</robot>
