<mujoco model="gripper_0doors_3boxes">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.02" iterations="4" ls_iterations="8" integrator="Euler" cone="elliptic" impratio="10">
    <flag eulerdamp="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0"/>
  </default>
  <visual><global offwidth="640" offheight="480"/></visual>
  <worldbody>
    <light pos="0 -0.5 1.5" dir="0 0.3 -1"/>
    <geom name="table" type="plane" size="0.7 0.6 0.01" rgba="0.85 0.85 0.8 1"/>
    <body name="hand" gravcomp="1">
      <joint name="hand_x" type="slide" axis="1 0 0" range="-0.5 0.5"/>
      <joint name="hand_y" type="slide" axis="0 1 0" range="-0.35 0.35"/>
      <joint name="hand_z" type="slide" axis="0 0 1" range="0.009000000000000001 0.35"/>
      <geom type="box" size="0.062 0.008 0.012" pos="0 -0.031 0" mass="0.3" rgba="0.3 0.4 0.8 1"/>
      <body name="finger_l" pos="-0.05 0 0" gravcomp="1">
        <joint name="finger_l" type="slide" axis="1 0 0" range="0 0.042"/>
        <geom name="finger_l" type="capsule" size="0.008 0.015" zaxis="0 1 0" mass="0.05" rgba="0.3 0.3 0.35 1"/>
      </body>
      <body name="finger_r" pos="0.05 0 0" gravcomp="1">
        <joint name="finger_r" type="slide" axis="-1 0 0" range="0 0.042"/>
        <geom name="finger_r" type="capsule" size="0.008 0.015" zaxis="0 1 0" mass="0.05" rgba="0.3 0.3 0.35 1"/>
      </body>
    </body>
    <body name="box0" pos="-0.2 0 0.02">
      <freejoint name="box0"/>
      <geom name="box0" type="box" size="0.02 0.02 0.02" mass="0.1" rgba="0.2 0.6 0.3 1"/>
    </body>
    <body name="box1" pos="0.0 0 0.02">
      <freejoint name="box1"/>
      <geom name="box1" type="box" size="0.02 0.02 0.02" mass="0.1" rgba="0.2 0.6 0.3 1"/>
    </body>
    <body name="box2" pos="0.2 0 0.02">
      <freejoint name="box2"/>
      <geom name="box2" type="box" size="0.02 0.02 0.02" mass="0.1" rgba="0.2 0.6 0.3 1"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="grip"><joint joint="finger_l" coef="0.5"/><joint joint="finger_r" coef="0.5"/></fixed>
  </tendon>
  <equality>
    <joint joint1="finger_l" joint2="finger_r"/>
  </equality>
  <contact>
    <pair geom1="finger_l" geom2="box0" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair geom1="finger_r" geom2="box0" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair geom1="table" geom2="box0" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001"/>
    <pair geom1="finger_l" geom2="box1" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair geom1="finger_r" geom2="box1" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair geom1="table" geom2="box1" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001"/>
    <pair geom1="finger_l" geom2="box2" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair geom1="finger_r" geom2="box2" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair geom1="table" geom2="box2" condim="3" friction="0.5 0.5 0.005 0.0001 0.0001"/>
  </contact>
  <actuator>
    <general name="vx" joint="hand_x" ctrlrange="-1 1" gainprm="10.0" biastype="affine" biasprm="0 0 -20.0"/>
    <general name="vy" joint="hand_y" ctrlrange="-1 1" gainprm="10.0" biastype="affine" biasprm="0 0 -20.0"/>
    <general name="vz" joint="hand_z" ctrlrange="-1 1" gainprm="10.0" biastype="affine" biasprm="0 0 -20.0"/>
    <general name="grip" tendon="grip" ctrlrange="-1 1" gainprm="3.0" biastype="affine"
             biasprm="3.0 -100.0 -4.5"/>
  </actuator>
</mujoco>
