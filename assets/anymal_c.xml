<!--
  ANYmal C (ANYbotics), written for quadtrot from the robot's published dimensions and masses.

  Conventions
  - Leg order LF, RF, LH, RH everywhere (bodies, joints, actuators, sensors).
  - Every body frame is parallel to the base frame at zero joint angles, so the joint axes read
    directly: HAA about +x, HFE and KFE about +y. Zero angles = straight legs (the `home` pose).
  - Units: metres, kilograms, radians, newton-metres.
  - The trunk carries an `imu` site at its centre with framequat, gyro and accelerometer sensors.
  - Only the floor collides with the robot (robot geoms: contype 0, conaffinity 1).
  - Feet: MuJoCo Menagerie's calibration of ANYmal's rubber feet, unchanged: soft contact (solimp
    width 31 mm; a loaded foot sinks about 19 mm), condim 6 with torsional and rolling friction
    (0.02, 0.01), impratio 100. Rolling friction resists the ball foot's roll during stance.

  Numbers: link offsets, masses and joint ranges are ANYmal C's published values (the public
  anymal_c_simple_description). Inertias are axis-aligned approximations of the published ones.
-->
<mujoco model="anymal_c">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" cone="elliptic" impratio="100"/>

  <default>
    <default class="anymal_c">
      <joint damping="1" frictionloss="0.1" armature="0.02"/>
      <position kp="400" kv="10" forcerange="-80 80" ctrlrange="-6.28 6.28"/>
      <default class="haa">
        <joint axis="1 0 0"/>
        <default class="haa_left">
          <joint range="-0.72 0.49"/>
        </default>
        <default class="haa_right">
          <joint range="-0.49 0.72"/>
        </default>
      </default>
      <default class="hfe">
        <joint axis="0 1 0" range="-9.42478 9.42478"/>
      </default>
      <default class="kfe">
        <joint axis="0 1 0" range="-9.42478 9.42478"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" rgba="0.85 0.33 0.1 1"/>
        <default class="visual_dark">
          <geom rgba="0.15 0.15 0.15 1"/>
        </default>
      </default>
      <default class="collision">
        <geom contype="0" conaffinity="1" group="3" rgba="0.5 0.5 0.5 0.4"/>
        <default class="foot">
          <geom type="sphere" size="0.03" priority="1" condim="6" friction="0.8 0.02 0.01"
              solimp="0.015 1 0.031" rgba="0.1 0.1 0.1 1" group="2"/>
        </default>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base" pos="0 0 0.631" childclass="anymal_c">
      <freejoint name="root"/>
      <inertial mass="19.2035" pos="0.0025 0 0.0502" diaginertia="0.2174 0.6396 0.6240"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      <geom name="trunk" class="collision" type="box" size="0.40 0.12 0.09"/>
      <geom class="collision" type="box" size="0.07 0.08 0.07" pos="0.46 0 0"/>
      <geom class="collision" type="box" size="0.07 0.08 0.07" pos="-0.46 0 0"/>
      <geom class="visual" type="box" size="0.385 0.12 0.09"/>
      <geom class="visual_dark" type="box" size="0.07 0.08 0.07" pos="0.46 0 0"/>
      <geom class="visual_dark" type="box" size="0.07 0.08 0.07" pos="-0.46 0 0"/>
      <geom class="visual_dark" type="capsule" size="0.03" fromto="-0.36 -0.06 0.14 -0.36 0.06 0.14"/>

      <!-- Left front -->
      <body name="LF_HIP" pos="0.2999 0.104 0">
        <inertial mass="2.781" pos="0.0567 0.0174 -0.0005" diaginertia="0.0033 0.0049 0.0058"/>
        <joint name="LF_HAA" class="haa_left"/>
        <geom class="visual_dark" type="cylinder" size="0.05 0.06" pos="0.0599 0.03 0" zaxis="0 1 0"/>
        <body name="LF_THIGH" pos="0.0599 0.08381 0">
          <inertial mass="3.071" pos="0 0.0308 -0.2457" diaginertia="0.0299 0.0296 0.0049"/>
          <joint name="LF_HFE" class="hfe"/>
          <geom name="LF_thigh" class="collision" type="capsule" size="0.04"
              fromto="0 0.05 -0.04 0 0.05 -0.25"/>
          <geom class="visual" type="capsule" size="0.04" fromto="0 0.05 0 0 0.05 -0.285"/>
          <body name="LF_SHANK" pos="0 0.1003 -0.285">
            <inertial mass="0.58842" pos="0.0613 0.0055 -0.0807" diaginertia="0.0088 0.0102 0.0015"/>
            <joint name="LF_KFE" class="kfe"/>
            <geom class="collision" type="capsule" size="0.02" fromto="0 0.01305 -0.03 0.0704 0.01305 -0.2524"/>
            <geom class="visual_dark" type="capsule" size="0.02" fromto="0 0.01305 0 0.08795 0.01305 -0.31547"/>
            <geom name="LF_foot" class="foot" pos="0.08795 0.01305 -0.31547"/>
          </body>
        </body>
      </body>

      <!-- Right front -->
      <body name="RF_HIP" pos="0.2999 -0.104 0">
        <inertial mass="2.781" pos="0.0568 -0.0174 -0.0005" diaginertia="0.0033 0.0049 0.0058"/>
        <joint name="RF_HAA" class="haa_right"/>
        <geom class="visual_dark" type="cylinder" size="0.05 0.06" pos="0.0599 -0.03 0" zaxis="0 1 0"/>
        <body name="RF_THIGH" pos="0.0599 -0.08381 0">
          <inertial mass="3.071" pos="0 -0.0308 -0.2457" diaginertia="0.0299 0.0296 0.0049"/>
          <joint name="RF_HFE" class="hfe"/>
          <geom name="RF_thigh" class="collision" type="capsule" size="0.04"
              fromto="0 -0.05 -0.04 0 -0.05 -0.25"/>
          <geom class="visual" type="capsule" size="0.04" fromto="0 -0.05 0 0 -0.05 -0.285"/>
          <body name="RF_SHANK" pos="0 -0.1003 -0.285">
            <inertial mass="0.58842" pos="0.0613 -0.0055 -0.0807" diaginertia="0.0088 0.0102 0.0015"/>
            <joint name="RF_KFE" class="kfe"/>
            <geom class="collision" type="capsule" size="0.02" fromto="0 -0.01305 -0.03 0.0704 -0.01305 -0.2524"/>
            <geom class="visual_dark" type="capsule" size="0.02" fromto="0 -0.01305 0 0.08795 -0.01305 -0.31547"/>
            <geom name="RF_foot" class="foot" pos="0.08795 -0.01305 -0.31547"/>
          </body>
        </body>
      </body>

      <!-- Left hind -->
      <body name="LH_HIP" pos="-0.2999 0.104 0">
        <inertial mass="2.781" pos="-0.0568 0.0174 -0.0005" diaginertia="0.0033 0.0049 0.0058"/>
        <joint name="LH_HAA" class="haa_left"/>
        <geom class="visual_dark" type="cylinder" size="0.05 0.06" pos="-0.0599 0.03 0" zaxis="0 1 0"/>
        <body name="LH_THIGH" pos="-0.0599 0.08381 0">
          <inertial mass="3.071" pos="0 0.0308 -0.2457" diaginertia="0.0299 0.0296 0.0049"/>
          <joint name="LH_HFE" class="hfe"/>
          <geom name="LH_thigh" class="collision" type="capsule" size="0.04"
              fromto="0 0.05 -0.04 0 0.05 -0.25"/>
          <geom class="visual" type="capsule" size="0.04" fromto="0 0.05 0 0 0.05 -0.285"/>
          <body name="LH_SHANK" pos="0 0.1003 -0.285">
            <inertial mass="0.58842" pos="-0.0613 0.0055 -0.0807" diaginertia="0.0088 0.0102 0.0015"/>
            <joint name="LH_KFE" class="kfe"/>
            <geom class="collision" type="capsule" size="0.02" fromto="0 0.01305 -0.03 -0.0704 0.01305 -0.2524"/>
            <geom class="visual_dark" type="capsule" size="0.02" fromto="0 0.01305 0 -0.08795 0.01305 -0.31547"/>
            <geom name="LH_foot" class="foot" pos="-0.08795 0.01305 -0.31547"/>
          </body>
        </body>
      </body>

      <!-- Right hind -->
      <body name="RH_HIP" pos="-0.2999 -0.104 0">
        <inertial mass="2.781" pos="-0.0567 -0.0174 -0.0005" diaginertia="0.0033 0.0049 0.0058"/>
        <joint name="RH_HAA" class="haa_right"/>
        <geom class="visual_dark" type="cylinder" size="0.05 0.06" pos="-0.0599 -0.03 0" zaxis="0 1 0"/>
        <body name="RH_THIGH" pos="-0.0599 -0.08381 0">
          <inertial mass="3.071" pos="0 -0.0308 -0.2457" diaginertia="0.0299 0.0296 0.0049"/>
          <joint name="RH_HFE" class="hfe"/>
          <geom name="RH_thigh" class="collision" type="capsule" size="0.04"
              fromto="0 -0.05 -0.04 0 -0.05 -0.25"/>
          <geom class="visual" type="capsule" size="0.04" fromto="0 -0.05 0 0 -0.05 -0.285"/>
          <body name="RH_SHANK" pos="0 -0.1003 -0.285">
            <inertial mass="0.58842" pos="-0.0613 -0.0055 -0.0807" diaginertia="0.0088 0.0102 0.0015"/>
            <joint name="RH_KFE" class="kfe"/>
            <geom class="collision" type="capsule" size="0.02" fromto="0 -0.01305 -0.03 -0.0704 -0.01305 -0.2524"/>
            <geom class="visual_dark" type="capsule" size="0.02" fromto="0 -0.01305 0 -0.08795 -0.01305 -0.31547"/>
            <geom name="RH_foot" class="foot" pos="-0.08795 -0.01305 -0.31547"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position class="anymal_c" name="LF_HAA" joint="LF_HAA"/>
    <position class="anymal_c" name="LF_HFE" joint="LF_HFE"/>
    <position class="anymal_c" name="LF_KFE" joint="LF_KFE"/>
    <position class="anymal_c" name="RF_HAA" joint="RF_HAA"/>
    <position class="anymal_c" name="RF_HFE" joint="RF_HFE"/>
    <position class="anymal_c" name="RF_KFE" joint="RF_KFE"/>
    <position class="anymal_c" name="LH_HAA" joint="LH_HAA"/>
    <position class="anymal_c" name="LH_HFE" joint="LH_HFE"/>
    <position class="anymal_c" name="LH_KFE" joint="LH_KFE"/>
    <position class="anymal_c" name="RH_HAA" joint="RH_HAA"/>
    <position class="anymal_c" name="RH_HFE" joint="RH_HFE"/>
    <position class="anymal_c" name="RH_KFE" joint="RH_KFE"/>
  </actuator>

  <sensor>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_acc" site="imu"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 0.631 1 0 0 0  0 0 0  0 0 0  0 0 0  0 0 0"
        ctrl="0 0 0  0 0 0  0 0 0  0 0 0"/>
  </keyframe>
</mujoco>
