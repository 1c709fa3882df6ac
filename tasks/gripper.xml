<!-- The gripper scene with all its objects, the mixed family's: a table, a two-finger gripper
     without an arm, three hinged doors at the back and three free boxes.  tasks/gripper_scene.py
     loads it, drops the boxes for the door family and the doors for pick, and places the door
     frames at mean_door_layout; each task then moves the frames (GripperFamily.physics_model).
     The numbers that the rewards and the experts also use are constants in gripper_scene.py
     (FINGER_*, HANDLE_*, DOOR_WIDTH, BOX_HALF, WORKSPACE, HAND_KV, MAX_SPEED); a test checks that
     this file agrees with them.

     Why these options:
     - timestep 0.02 s, 2 substeps a control step: half the physics of 0.01 s x 4 for the same
       0.04 s control step; MuJoCo softens contacts to a 2-step time constant, which leaves a box
       0.4 mm into the table and a grasp that creeps < 1 mm/s; the experts succeed as at 0.01 s.
     - iterations 4 / ls_iterations 8: MJX's Newton solver converges in a few iterations on these
       small problems; every extra iteration is paid on every substep of every env.
     - Euler with eulerdamp disabled: no damping factorisation per step; every gain is explicit
       and stable at this step (hand kv dt / m = 1.0, finger w dt = 0.63, door b dt / I = 0.17).
     - elliptic cone, impratio 10: a pyramidal cone (even at 50 iterations) let a lifted box creep
       out of the fingers in about 2 s (MuJoCo, 0.01 s steps); elliptic with impratio 10 holds it
       (creep < 1 mm/s), and costs 3 rows a contact instead of 4.
     - condim 3 everywhere: no torsional or rolling friction rows.
     - every geom has contype = conaffinity = 0: only the <contact><pair>s below collide
       (fingers-handles, fingers-boxes, boxes-table); the hand, door panels, fingers-table and
       boxes among themselves never collide, which keeps the contact count static and small
       (door 6 contacts, pick 24, mixed 30).  Boxes start in separate columns, and the expert
       lifts the goal box straight up, so box-box contacts are not needed.
     - gravcomp on the hand and fingers: the servos then hold height without a steady-state sag.
     Some numbers carry the last digits of the Python sums they were first written from
     (0.009000000000000001 = FINGER_RADIUS + 0.001): the shipped checkpoints were trained in that
     model, bit for bit. -->
<mujoco model="gripper_3doors_3boxes">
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
    <!-- The grasp centre, midway between the fingers, moves on slide joints limited to WORKSPACE.
         The fingers are capsules along y, crossing the vertical handle bars at right angles: the
         contact normal is then along x wherever along the finger the bar sits (two round fingers
         squeezing a parallel round bar would push it out of the grasp at the slightest offset). -->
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
    <!-- Each door: a frame post, a panel on a damped hinge at its left edge that swings towards
         the gripper (-y) on opening, and a vertical bar handle in front of it on two arms.  The
         bar spins freely about its own axis: a door turns under the grasp, and a bar fixed to it
         would have to slide against both fingers in opposite directions, which cancels their
         friction and lets the bar slip out of the grasp.  The armature keeps the tiny bar inertia
         well conditioned.  The frames' pos is replaced by mean_door_layout on loading. -->
    <body name="door0_frame" pos="-0.455 0.3 0">
      <geom type="box" size="0.01 0.02 0.125" pos="-0.01 0.01 0.125" rgba="0.4 0.3 0.2 1"/>
      <body name="door0">
        <joint name="door0" type="hinge" axis="0 0 -1" range="0 1.75" damping="0.1"/>
        <geom name="door0_panel" type="box" size="0.13 0.01 0.125" pos="0.13 0.01 0.125" mass="0.5" rgba="0.75 0.6 0.4 1"/>
        <geom type="box" size="0.006 0.03 0.006" pos="0.22 -0.03 0.16" mass="0" rgba="0.3 0.3 0.3 1"/>
        <geom type="box" size="0.006 0.03 0.006" pos="0.22 -0.03 0.07999999999999999" mass="0" rgba="0.3 0.3 0.3 1"/>
        <body name="door0_handle" pos="0.22 -0.06 0.12">
          <joint name="door0_handle" type="hinge" axis="0 0 1" armature="0.0001"/>
          <geom name="door0_handle" type="capsule" size="0.01 0.04" mass="0.02" rgba="0.2 0.2 0.2 1"/>
        </body>
      </body>
    </body>
    <body name="door1_frame" pos="-0.13 0.3 0">
      <geom type="box" size="0.01 0.02 0.125" pos="-0.01 0.01 0.125" rgba="0.4 0.3 0.2 1"/>
      <body name="door1">
        <joint name="door1" type="hinge" axis="0 0 -1" range="0 1.75" damping="0.1"/>
        <geom name="door1_panel" type="box" size="0.13 0.01 0.125" pos="0.13 0.01 0.125" mass="0.5" rgba="0.75 0.6 0.4 1"/>
        <geom type="box" size="0.006 0.03 0.006" pos="0.22 -0.03 0.16" mass="0" rgba="0.3 0.3 0.3 1"/>
        <geom type="box" size="0.006 0.03 0.006" pos="0.22 -0.03 0.07999999999999999" mass="0" rgba="0.3 0.3 0.3 1"/>
        <body name="door1_handle" pos="0.22 -0.06 0.12">
          <joint name="door1_handle" type="hinge" axis="0 0 1" armature="0.0001"/>
          <geom name="door1_handle" type="capsule" size="0.01 0.04" mass="0.02" rgba="0.2 0.2 0.2 1"/>
        </body>
      </body>
    </body>
    <body name="door2_frame" pos="0.195 0.3 0">
      <geom type="box" size="0.01 0.02 0.125" pos="-0.01 0.01 0.125" rgba="0.4 0.3 0.2 1"/>
      <body name="door2">
        <joint name="door2" type="hinge" axis="0 0 -1" range="0 1.75" damping="0.1"/>
        <geom name="door2_panel" type="box" size="0.13 0.01 0.125" pos="0.13 0.01 0.125" mass="0.5" rgba="0.75 0.6 0.4 1"/>
        <geom type="box" size="0.006 0.03 0.006" pos="0.22 -0.03 0.16" mass="0" rgba="0.3 0.3 0.3 1"/>
        <geom type="box" size="0.006 0.03 0.006" pos="0.22 -0.03 0.07999999999999999" mass="0" rgba="0.3 0.3 0.3 1"/>
        <body name="door2_handle" pos="0.22 -0.06 0.12">
          <joint name="door2_handle" type="hinge" axis="0 0 1" armature="0.0001"/>
          <geom name="door2_handle" type="capsule" size="0.01 0.04" mass="0.02" rgba="0.2 0.2 0.2 1"/>
        </body>
      </body>
    </body>
    <!-- The boxes rest in BOX_COLUMNS; each task puts them elsewhere in their qpos. -->
    <body name="box0" pos="-0.2 0 0.02">
      <freejoint name="box0"/>
      <geom name="box0" type="box" size="0.02 0.02 0.02" mass="0.1" rgba="0.2 0.6 0.3 1"/>
    </body>
    <body name="box1" pos="0 0 0.02">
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
  <!-- Friction: sliding 1 for the grasp (fingers), 0.5 box-table so that closing fingers can
       centre a box; torsional and rolling are unused at condim 3. -->
  <contact>
    <pair geom1="finger_l" geom2="door0_handle" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair geom1="finger_r" geom2="door0_handle" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair geom1="finger_l" geom2="door1_handle" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair geom1="finger_r" geom2="door1_handle" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair geom1="finger_l" geom2="door2_handle" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
    <pair geom1="finger_r" geom2="door2_handle" condim="3" friction="1 1 0.005 0.0001 0.0001"/>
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
  <!-- Velocity servos on the hand: force = HAND_KV (MAX_SPEED ctrl - qvel), kv 20 N s/m and
       0.5 m/s at |ctrl| = 1.  The grip: a position servo (kp 100 N/m, kd 4.5 N s/m, about
       critical for a 5 cm finger) on the mean finger closure, whose target 0.03 (1 + ctrl) m
       runs past the fingers' 0.042 m of travel at ctrl = +1, so closed fingers squeeze. -->
  <actuator>
    <general name="vx" joint="hand_x" ctrlrange="-1 1" gainprm="10" biastype="affine" biasprm="0 0 -20"/>
    <general name="vy" joint="hand_y" ctrlrange="-1 1" gainprm="10" biastype="affine" biasprm="0 0 -20"/>
    <general name="vz" joint="hand_z" ctrlrange="-1 1" gainprm="10" biastype="affine" biasprm="0 0 -20"/>
    <general name="grip" tendon="grip" ctrlrange="-1 1" gainprm="3" biastype="affine" biasprm="3 -100 -4.5"/>
  </actuator>
</mujoco>
