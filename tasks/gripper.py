"""The 3D gripper families ``door``, ``pick`` and ``mixed``, over one generated MJX scene.

Scene (``build_scene(n_doors, n_boxes)``): a table plane at z = 0; a two-finger gripper without an
arm, moved by x/y/z velocity servos on slide joints, whose fingers hang below the hand and close
along world x; ``n_doors`` doors in a row at the back (each a panel on a damped vertical hinge,
hung on a mocap frame so that the layout can be jittered per task, with a vertical bar handle in
front of it); ``n_boxes`` free boxes on the table in front of the doors.

Task (``GripperTask``): the door frames' positions, the boxes' start positions and ``goal_idx``:
``goal_idx < n_doors`` means "open door ``goal_idx``", otherwise "pick box ``goal_idx - n_doors``".
``door`` is (3 doors, 0 boxes), ``pick`` (0, 3), ``mixed`` (3, 3) with any of the six tasks.

Success: a door task when the goal handle has moved >= 20 cm from its closed position; a pick task
when the goal box is held between the closed fingers and within 2 cm of its goal location, which is
``LIFT`` (10 cm) straight above the box's start.  The goal location follows from a rule that is the
same for every slot, so it need not be observed, and nothing about it identifies the goal box.

Observation (all positions times ``OBS_SCALE``, velocities over ``MAX_SPEED``, finger closure over
its travel), in this order: gripper position [3], gripper velocity [3], finger closure and its
rate [2], each handle's position [3 * n_doors], each box's position [3 * n_boxes], the deltas
object - gripper for each handle then each box [3 * (n_doors + n_boxes)].  Sizes: door 26, pick 26,
mixed 44.  Nothing in it depends on ``goal_idx``.

Action [4] in [-1, 1]: gripper velocity (x, y, z) times ``MAX_SPEED`` m/s, and the grip command
(-1 open ... +1 closed; a position servo on the mean finger closure).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import mujoco
from flax import struct
from mujoco import mjx

from tasks.base import TaskFamily

# ---- physics constants -------------------------------------------------------------------------
TIMESTEP = 0.01  # s: contact time constant 0.02 s needs <= 0.01 s steps
N_FRAMES = 4  # physics steps per control step: a control step is 0.04 s, an episode 4 s
HORIZON = 100
MAX_SPEED = 0.5  # m/s at |action| = 1
HAND_KV = 20.0  # N s/m: velocity servo gain; time constant hand mass / kv = 0.02 s
HAND_MASS = 0.3  # kg (palm; each finger adds FINGER_MASS)
FINGER_MASS = 0.05
FINGER_RADIUS = 0.008  # m: capsule fingers, vertical
FINGER_HALF = 0.015  # m: half length of a finger's capsule segment
FINGER_OPEN = 0.05  # m: finger axis to grasp centre when fully open (gap 8.4 cm)
FINGER_TRAVEL = FINGER_OPEN - FINGER_RADIUS  # m: closure q at which the fingers touch
GRIP_KP = 100.0  # N/m: finger position servo
GRIP_KD = 4.5  # N s/m: about critical for a 5 cm finger
GRIP_TARGET_CLOSED = 0.06  # m: target closure at grip = +1, beyond FINGER_TRAVEL so it squeezes
HAND_Z_MIN = FINGER_RADIUS + FINGER_HALF + 0.001  # grasp centre height at which fingertips touch z=0

# Workspace of the grasp centre (the hand's slide joints are limited to it).
WORKSPACE = ((-0.5, 0.5), (-0.35, 0.35), (HAND_Z_MIN, 0.35))

# Doors: hinge at the left edge of each panel, which swings towards the gripper (-y) on opening.
N_DOORS = 3
DOOR_X = (-0.3, 0.0, 0.3)  # nominal hinge-frame x of each door is DOOR_X - DOOR_WIDTH / 2
DOOR_Y = 0.3  # front face of the closed panels
DOOR_WIDTH = 0.26
DOOR_HEIGHT = 0.25
DOOR_THICK = 0.02
DOOR_MASS = 0.5
DOOR_DAMPING = 0.1  # N m s/rad: a door moves only while pulled and stays where it is left
DOOR_RANGE = 1.75  # rad: opening limit (100 deg)
DOOR_JITTER = 0.03  # m: uniform jitter of each door frame in x and y per task
HANDLE_RADIUS = 0.01
HANDLE_HALF = 0.04
HANDLE_OFFSET = (0.22, -0.06, 0.12)  # handle bar centre in the door frame (closed: world axes)
HANDLE_ARM = math.hypot(HANDLE_OFFSET[0], HANDLE_OFFSET[1])
DOOR_SUCCESS = 0.20  # m of handle displacement

# Boxes: start inside one of N_BOXES columns of the table (a random permutation), so they never
# overlap and an open gripper around one never touches another.
N_BOXES = 3
BOX_HALF = 0.02
BOX_MASS = 0.1
BOX_COLUMNS = (-0.2, 0.0, 0.2)
BOX_JITTER_X = 0.05
BOX_Y = (-0.15, 0.05)
LIFT = 0.10  # m: goal location = start + LIFT * z
PICK_RADIUS = 0.02

# Gripper start.
START_LOW = (-0.1, -0.25, 0.15)
START_HIGH = (0.1, -0.15, 0.2)

OBS_SCALE = 5.0  # per metre: 20 cm units, the workspace is about [-2.5, 2.5]

# Friction of the explicit pairs: sliding 1 for the grasp (fingers), 0.5 box-table so that closing
# fingers can centre a box; torsional/rolling are unused at condim 3.
_GRASP_FRICTION = "1 1 0.005 0.0001 0.0001"
_TABLE_FRICTION = "0.5 0.5 0.005 0.0001 0.0001"


def _door_frame_x(i: int) -> float:
    return DOOR_X[i] - DOOR_WIDTH / 2


def build_scene(n_doors: int, n_boxes: int) -> str:
    """The MJCF of a scene with ``n_doors`` doors and ``n_boxes`` boxes (0..3 each)."""
    assert 0 <= n_doors <= N_DOORS and 0 <= n_boxes <= N_BOXES
    (x0, x1), (y0, y1), (z0, z1) = WORKSPACE
    hx, hy, hz = HANDLE_OFFSET
    doors, boxes, pairs = [], [], []
    for i in range(n_doors):
        doors.append(f"""
    <body name="door{i}_frame" mocap="true" pos="{_door_frame_x(i)} {DOOR_Y} 0">
      <geom type="box" size="0.01 0.02 {DOOR_HEIGHT / 2}" pos="-0.01 {DOOR_THICK / 2} {DOOR_HEIGHT / 2}" rgba="0.4 0.3 0.2 1"/>
      <body name="door{i}">
        <joint name="door{i}" type="hinge" axis="0 0 -1" range="0 {DOOR_RANGE}" damping="{DOOR_DAMPING}"/>
        <geom name="door{i}_panel" type="box" size="{DOOR_WIDTH / 2} {DOOR_THICK / 2} {DOOR_HEIGHT / 2}"
              pos="{DOOR_WIDTH / 2} {DOOR_THICK / 2} {DOOR_HEIGHT / 2}" mass="{DOOR_MASS}" rgba="0.75 0.6 0.4 1"/>
        <geom type="box" size="0.006 {-hy / 2} 0.006" pos="{hx} {hy / 2} {hz + HANDLE_HALF}" mass="0" rgba="0.3 0.3 0.3 1"/>
        <geom type="box" size="0.006 {-hy / 2} 0.006" pos="{hx} {hy / 2} {hz - HANDLE_HALF}" mass="0" rgba="0.3 0.3 0.3 1"/>
        <geom name="door{i}_handle" type="capsule" size="{HANDLE_RADIUS} {HANDLE_HALF}" pos="{hx} {hy} {hz}"
              mass="0.02" rgba="0.2 0.2 0.2 1"/>
      </body>
    </body>""")
        for f in ("finger_l", "finger_r"):
            pairs.append(f'<pair geom1="{f}" geom2="door{i}_handle" condim="3" friction="{_GRASP_FRICTION}"/>')
    for j in range(n_boxes):
        boxes.append(f"""
    <body name="box{j}" pos="{BOX_COLUMNS[j]} 0 {BOX_HALF}">
      <freejoint name="box{j}"/>
      <geom name="box{j}" type="box" size="{BOX_HALF} {BOX_HALF} {BOX_HALF}" mass="{BOX_MASS}" rgba="0.2 0.6 0.3 1"/>
    </body>""")
        for f in ("finger_l", "finger_r"):
            pairs.append(f'<pair geom1="{f}" geom2="box{j}" condim="3" friction="{_GRASP_FRICTION}"/>')
        pairs.append(f'<pair geom1="table" geom2="box{j}" condim="3" friction="{_TABLE_FRICTION}"/>')
    kv, vmax = HAND_KV, MAX_SPEED
    mid = GRIP_TARGET_CLOSED / 2  # closure target = mid * (1 + grip)
    finger = (f'type="capsule" size="{FINGER_RADIUS} {FINGER_HALF}" mass="{FINGER_MASS}" '
              f'rgba="0.3 0.3 0.35 1"')
    # Why these options:
    # - iterations 4 / ls_iterations 8: MJX's Newton solver converges in a few iterations on these
    #   small problems; every extra iteration is paid on every substep of every env.
    # - Euler with eulerdamp disabled: no damping factorisation per step; all gains are explicit
    #   and stable at this step (kv dt / m = 0.5, grip w dt = 0.45, door b dt / I = 0.09).
    # - pyramidal cone (condim 3, 4 rows a contact): cheaper than elliptic in MJX and holds the
    #   grasp here; impratio 1 is then irrelevant.
    # - every geom has contype = conaffinity = 0: only the <contact><pair>s below collide
    #   (fingers-handles, fingers-boxes, boxes-table); the hand, door panels and boxes among
    #   themselves never collide, which keeps the contact count static and small.
    # - gravcomp on the hand and fingers: the servos then hold height without a steady-state sag.
    return f"""
<mujoco model="gripper_{n_doors}doors_{n_boxes}boxes">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{TIMESTEP}" iterations="4" ls_iterations="8" integrator="Euler" cone="pyramidal">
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
      <joint name="hand_x" type="slide" axis="1 0 0" range="{x0} {x1}"/>
      <joint name="hand_y" type="slide" axis="0 1 0" range="{y0} {y1}"/>
      <joint name="hand_z" type="slide" axis="0 0 1" range="{z0} {z1}"/>
      <geom type="box" size="{FINGER_OPEN + 0.012} 0.012 0.008" pos="0 0 {FINGER_HALF + 0.016}" mass="{HAND_MASS}" rgba="0.3 0.4 0.8 1"/>
      <body name="finger_l" pos="{-FINGER_OPEN} 0 0" gravcomp="1">
        <joint name="finger_l" type="slide" axis="1 0 0" range="0 {FINGER_TRAVEL}"/>
        <geom name="finger_l" {finger}/>
      </body>
      <body name="finger_r" pos="{FINGER_OPEN} 0 0" gravcomp="1">
        <joint name="finger_r" type="slide" axis="-1 0 0" range="0 {FINGER_TRAVEL}"/>
        <geom name="finger_r" {finger}/>
      </body>
    </body>{''.join(doors)}{''.join(boxes)}
  </worldbody>
  <tendon>
    <fixed name="grip"><joint joint="finger_l" coef="0.5"/><joint joint="finger_r" coef="0.5"/></fixed>
  </tendon>
  <equality>
    <joint joint1="finger_l" joint2="finger_r"/>
  </equality>
  <contact>
    {chr(10).join('    ' + p for p in pairs).strip()}
  </contact>
  <actuator>
    <general name="vx" joint="hand_x" ctrlrange="-1 1" gainprm="{kv * vmax}" biastype="affine" biasprm="0 0 {-kv}"/>
    <general name="vy" joint="hand_y" ctrlrange="-1 1" gainprm="{kv * vmax}" biastype="affine" biasprm="0 0 {-kv}"/>
    <general name="vz" joint="hand_z" ctrlrange="-1 1" gainprm="{kv * vmax}" biastype="affine" biasprm="0 0 {-kv}"/>
    <general name="grip" tendon="grip" ctrlrange="-1 1" gainprm="{GRIP_KP * mid}" biastype="affine"
             biasprm="{GRIP_KP * mid} {-GRIP_KP} {-GRIP_KD}"/>
  </actuator>
</mujoco>
"""
