"""The 3D gripper families ``door``, ``pick`` and ``mixed``, over one generated MJX scene.

Scene (``build_scene(n_doors, n_boxes)``): a table plane at z = 0; a two-finger gripper without an
arm, moved by x/y/z velocity servos on slide joints, whose two capsule fingers point forward (+y)
and close along world x; ``n_doors`` doors in a row at the back (each a panel on a damped vertical
hinge, with a vertical bar handle in front of it that is free to spin about its own axis);
``n_boxes`` free boxes on the table in front of the doors.  The gripper position is the grasp
centre, midway between the fingers.

Task (``GripperTask``): the door layout, the boxes' start positions and ``goal_idx``:
``goal_idx < n_doors`` means "open door ``goal_idx``", otherwise "pick box ``goal_idx - n_doors``".
``door`` is (3 doors, 0 boxes), ``pick`` (0, 3), ``mixed`` (3, 3) with any of the six tasks.
The layout (``door_layout``) places the closed panels left to right across the workspace's width,
at least ``DOOR_GAP`` apart (uniformly over all such rows), each at its own depth; the task's
physics model (``physics_model``) moves the door frames there, so every task is its own scene.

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
TIMESTEP = 0.02  # s
N_FRAMES = 2  # physics steps per control step: a control step is 0.04 s, an episode 4 s
HORIZON = 100
MAX_SPEED = 0.5  # m/s at |action| = 1
HAND_KV = 20.0  # N s/m: velocity servo gain; time constant hand mass / kv = 0.02 s
HAND_MASS = 0.3  # kg (palm; each finger adds FINGER_MASS)
FINGER_MASS = 0.05
FINGER_RADIUS = 0.008  # m: capsule fingers, horizontal along y (pointing forward)
FINGER_HALF = 0.015  # m: half length of a finger's capsule segment
FINGER_OPEN = 0.05  # m: finger axis to grasp centre when fully open (gap 8.4 cm)
FINGER_TRAVEL = FINGER_OPEN - FINGER_RADIUS  # m: closure q at which the fingers touch
GRIP_KP = 100.0  # N/m: finger position servo
GRIP_KD = 4.5  # N s/m: about critical for a 5 cm finger
GRIP_TARGET_CLOSED = 0.06  # m: target closure at grip = +1, beyond FINGER_TRAVEL so it squeezes
HAND_Z_MIN = FINGER_RADIUS + 0.001  # grasp centre height at which the fingers touch z = 0

# Workspace of the grasp centre (the hand's slide joints are limited to it).
WORKSPACE = ((-0.5, 0.5), (-0.35, 0.35), (HAND_Z_MIN, 0.35))

# Doors: hinge at the left edge of each panel, which swings towards the gripper (-y) on opening.
# Per task, the closed panels lie in DOOR_ROW, in slot order from left to right, at least DOOR_GAP
# apart, and each front face at DOOR_Y +- DOOR_Y_JITTER: every handle stays inside the workspace,
# also along the expert's pull, and in mixed clear of the boxes.
N_DOORS = 3
DOOR_ROW = WORKSPACE[0]  # x range of the row of closed panels
DOOR_GAP = 0.02  # m: least gap between neighbouring panels
DOOR_Y = 0.3  # mean front face of the closed panels
DOOR_Y_JITTER = 0.03  # m: each door's depth is uniform in DOOR_Y +- this
DOOR_WIDTH = 0.26
DOOR_HEIGHT = 0.25
DOOR_THICK = 0.02
DOOR_MASS = 0.5
DOOR_DAMPING = 0.1  # N m s/rad: a door moves only while pulled and stays where it is left
DOOR_RANGE = 1.75  # rad: opening limit (100 deg)
HANDLE_RADIUS = 0.01
HANDLE_HALF = 0.04
HANDLE_OFFSET = (0.22, -0.06, 0.12)  # handle bar centre in the door frame (closed: world axes)
# The bar spins freely about its own axis: a door turns under the grasp, and a bar fixed to it would
# have to slide against both fingers in opposite directions, which cancels their friction and lets
# the bar slip out of the grasp.  The armature keeps the tiny bar inertia well conditioned.
HANDLE_ARMATURE = 1e-4
DOOR_SUCCESS = 0.20  # m of handle displacement

# Boxes: start inside one of N_BOXES columns of the table (a random permutation), so they never
# overlap and an open gripper around one never touches another.
N_BOXES = 3
BOX_HALF = 0.02
BOX_MASS = 0.1
# Boxes start at their resting height: the soft box-table contact holds a box this far (measured in
# MJX at these solver settings) into the table; starting higher would drop it at the first step.
BOX_SINK = 0.0004
BOX_COLUMNS = (-0.2, 0.0, 0.2)
BOX_JITTER_X = 0.05
BOX_Y = (-0.15, 0.05)
LIFT = 0.10  # m: goal location = start + LIFT * z
PICK_RADIUS = 0.02
PLACED_BONUS = 1.0  # box reward per step while the task's success holds (held within PICK_RADIUS)

# Gripper start.
START_LOW = (-0.1, -0.25, 0.15)
START_HIGH = (0.1, -0.15, 0.2)

OBS_SCALE = 5.0  # per metre: 20 cm units, the workspace is about [-2.5, 2.5]

# Friction of the explicit pairs: sliding 1 for the grasp (fingers), 0.5 box-table so that closing
# fingers can centre a box; torsional/rolling are unused at condim 3.
_GRASP_FRICTION = "1 1 0.005 0.0001 0.0001"
_TABLE_FRICTION = "0.5 0.5 0.005 0.0001 0.0001"


def _door_row_slack(n_doors: int) -> float:
    """The free width (m) of DOOR_ROW once ``n_doors`` panels and their least gaps are placed."""
    return DOOR_ROW[1] - DOOR_ROW[0] - n_doors * DOOR_WIDTH - (n_doors - 1) * DOOR_GAP


def _door_row_x(shift: jax.Array) -> jax.Array:
    """Hinge-frame x (the panels' left edges) [n_doors] of the row whose door ``i`` is pushed
    ``shift[i]`` (non-decreasing, within the slack) right of the tightest packing at the left."""
    return DOOR_ROW[0] + jnp.arange(shift.shape[0]) * (DOOR_WIDTH + DOOR_GAP) + shift


def door_layout(key: jax.Array, n_doors: int) -> jax.Array:
    """A random row of doors: hinge-frame positions [n_doors, 3] (m), the foot of each hinge.

    Sorted uniform shifts split the slack into the n_doors + 1 gaps uniformly over the simplex, so
    every non-overlapping row in DOOR_ROW is equally likely; each door's depth is drawn apart.
    """
    key_x, key_y = jax.random.split(key)
    shift = jnp.sort(jax.random.uniform(key_x, (n_doors,), maxval=_door_row_slack(n_doors)))
    y = DOOR_Y + jax.random.uniform(key_y, (n_doors,), minval=-DOOR_Y_JITTER, maxval=DOOR_Y_JITTER)
    return jnp.stack([_door_row_x(shift), y, jnp.zeros(n_doors)], -1)


def mean_door_layout(n_doors: int) -> jax.Array:
    """The expected row of ``door_layout`` [n_doors, 3]: even gaps, every door at DOOR_Y.  The
    scene's MJCF places the doors here; each task's ``physics_model`` moves them."""
    shift = _door_row_slack(n_doors) * jnp.arange(1, n_doors + 1) / (n_doors + 1)
    return jnp.stack([_door_row_x(shift), jnp.full(n_doors, DOOR_Y), jnp.zeros(n_doors)], -1)


def build_scene(n_doors: int, n_boxes: int) -> str:
    """The MJCF of a scene with ``n_doors`` doors and ``n_boxes`` boxes (0..3 each)."""
    assert 0 <= n_doors <= N_DOORS and 0 <= n_boxes <= N_BOXES
    (x0, x1), (y0, y1), (z0, z1) = WORKSPACE
    hx, hy, hz = HANDLE_OFFSET
    doors, boxes, pairs = [], [], []
    for i, (fx, fy, fz) in enumerate(mean_door_layout(n_doors).tolist()):
        doors.append(f"""
    <body name="door{i}_frame" pos="{fx} {fy} {fz}">
      <geom type="box" size="0.01 0.02 {DOOR_HEIGHT / 2}" pos="-0.01 {DOOR_THICK / 2} {DOOR_HEIGHT / 2}" rgba="0.4 0.3 0.2 1"/>
      <body name="door{i}">
        <joint name="door{i}" type="hinge" axis="0 0 -1" range="0 {DOOR_RANGE}" damping="{DOOR_DAMPING}"/>
        <geom name="door{i}_panel" type="box" size="{DOOR_WIDTH / 2} {DOOR_THICK / 2} {DOOR_HEIGHT / 2}"
              pos="{DOOR_WIDTH / 2} {DOOR_THICK / 2} {DOOR_HEIGHT / 2}" mass="{DOOR_MASS}" rgba="0.75 0.6 0.4 1"/>
        <geom type="box" size="0.006 {-hy / 2} 0.006" pos="{hx} {hy / 2} {hz + HANDLE_HALF}" mass="0" rgba="0.3 0.3 0.3 1"/>
        <geom type="box" size="0.006 {-hy / 2} 0.006" pos="{hx} {hy / 2} {hz - HANDLE_HALF}" mass="0" rgba="0.3 0.3 0.3 1"/>
        <body name="door{i}_handle" pos="{hx} {hy} {hz}">
          <joint name="door{i}_handle" type="hinge" axis="0 0 1" armature="{HANDLE_ARMATURE}"/>
          <geom name="door{i}_handle" type="capsule" size="{HANDLE_RADIUS} {HANDLE_HALF}" mass="0.02" rgba="0.2 0.2 0.2 1"/>
        </body>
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
    # Fingers are capsules along y, crossing the vertical handle bars at right angles: the contact
    # normal is then along x wherever along the finger the bar sits (two round fingers squeezing a
    # parallel round bar would push it out of the grasp at the slightest offset).
    finger = (
        f'type="capsule" size="{FINGER_RADIUS} {FINGER_HALF}" zaxis="0 1 0" mass="{FINGER_MASS}" rgba="0.3 0.3 0.35 1"'
    )
    # Why these options:
    # - timestep 0.02 s, 2 substeps a control step: half the physics of 0.01 s x 4 for the same
    #   0.04 s control step; MuJoCo softens contacts to a 2-step time constant, which leaves a box
    #   0.4 mm into the table and a grasp that creeps < 1 mm/s; the experts succeed as at 0.01 s.
    # - iterations 4 / ls_iterations 8: MJX's Newton solver converges in a few iterations on these
    #   small problems; every extra iteration is paid on every substep of every env.
    # - Euler with eulerdamp disabled: no damping factorisation per step; every gain is explicit
    #   and stable at this step (hand kv dt / m = 1.0, finger w dt = 0.63, door b dt / I = 0.17).
    # - elliptic cone, impratio 10: a pyramidal cone (even at 50 iterations) let a lifted box creep
    #   out of the fingers in about 2 s (MuJoCo, 0.01 s steps); elliptic with impratio 10 holds it (creep < 1 mm/s), and
    #   costs 3 rows a contact instead of 4.
    # - condim 3 everywhere: no torsional or rolling friction rows.
    # - every geom has contype = conaffinity = 0: only the <contact><pair>s below collide
    #   (fingers-handles, fingers-boxes, boxes-table); the hand, door panels, fingers-table and
    #   boxes among themselves never collide, which keeps the contact count static and small
    #   (door 6 contacts, pick 24, mixed 30).  Boxes start in separate columns, and the expert
    #   lifts the goal box straight up, so box-box contacts are not needed.
    # - gravcomp on the hand and fingers: the servos then hold height without a steady-state sag.
    return f"""
<mujoco model="gripper_{n_doors}doors_{n_boxes}boxes">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{TIMESTEP}" iterations="4" ls_iterations="8" integrator="Euler" cone="elliptic" impratio="10">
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
      <geom type="box" size="{FINGER_OPEN + 0.012} 0.008 0.012" pos="0 {-FINGER_HALF - 0.016} 0" mass="{HAND_MASS}" rgba="0.3 0.4 0.8 1"/>
      <body name="finger_l" pos="{-FINGER_OPEN} 0 0" gravcomp="1">
        <joint name="finger_l" type="slide" axis="1 0 0" range="0 {FINGER_TRAVEL}"/>
        <geom name="finger_l" {finger}/>
      </body>
      <body name="finger_r" pos="{FINGER_OPEN} 0 0" gravcomp="1">
        <joint name="finger_r" type="slide" axis="-1 0 0" range="0 {FINGER_TRAVEL}"/>
        <geom name="finger_r" {finger}/>
      </body>
    </body>{"".join(doors)}{"".join(boxes)}
  </worldbody>
  <tendon>
    <fixed name="grip"><joint joint="finger_l" coef="0.5"/><joint joint="finger_r" coef="0.5"/></fixed>
  </tendon>
  <equality>
    <joint joint1="finger_l" joint2="finger_r"/>
  </equality>
  <contact>
    {chr(10).join("    " + p for p in pairs).strip()}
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


# ---- scripted expert -----------------------------------------------------------------------------
EXPERT_GAIN = 8.0  # 1/s: commanded velocity = gain * position error
PRE_GRASP = 0.08  # m: a door's handle is approached along +y from this far in front of it
LANE = 0.01  # m: x/z alignment with the handle before moving in along y
NEAR = 0.008  # m: close the fingers within this distance of the grasp point
DOOR_OPEN_ANGLE = math.radians(70)  # the expert pulls to here: handle displacement 0.26 m
PULL_LEAD = 0.04  # m: while pulling, aim this far ahead of the handle along its arc
GRAVITY = 9.81
CARRY_SPEED = 0.2  # m/s: at most this fast (per axis) with an object in hand, so it does not slip
FINGERS_OPEN = 0.005  # m: closure below which the fingers count as open
FINGERS_STILL = 0.02  # m/s: the grasp is settled (fingers still) before pulling or lifting
SAFE_Z = 0.07  # m: grasp-centre height at which open fingers clear the boxes
GESTURE_ABOVE = 0.05  # m: the pick gesture hovers this far above the box's top face
CLOSURE_ON_BAR = FINGER_TRAVEL - HANDLE_RADIUS
CLOSURE_ON_BOX = FINGER_TRAVEL - BOX_HALF
BOX_SQUEEZE = (0.01, 0.008)  # m: box_in_hand's closure window, below and above CLOSURE_ON_BOX


@struct.dataclass
class GripperTask:
    door_pos: jax.Array  # [n_doors, 3] hinge-frame positions (m), left to right = observation slot order
    box_pos: jax.Array  # [n_boxes, 3] box start centres (m), in observation slot order
    goal_idx: jax.Array  # [] int32: < n_doors opens that door, else picks box goal_idx - n_doors


def _rot_open(v: jax.Array, angle: jax.Array) -> jax.Array:
    """Rotates ``v`` [..., 3] about -z by ``angle`` [...] (the doors' opening direction)."""
    c, s = jnp.cos(angle), jnp.sin(angle)
    return jnp.stack([c * v[..., 0] + s * v[..., 1], -s * v[..., 0] + c * v[..., 1], v[..., 2]], -1)


def _velocity_action(target, pos, grip, max_speed=MAX_SPEED, feedforward=0.0) -> jax.Array:
    """P-control towards ``target`` at most ``max_speed`` per axis, plus a ``feedforward``
    velocity [3], and the grip command: [4]."""
    vel = (jnp.clip(EXPERT_GAIN * (target - pos), -max_speed, max_speed) + feedforward) / MAX_SPEED
    return jnp.concatenate([vel, grip[None]])


class GripperFamily(TaskFamily):
    """A gripper scene with ``n_doors`` doors and ``n_boxes`` boxes; tasks open one or pick one."""

    horizon = HORIZON
    goal_dim = 3
    n_doors: int
    n_boxes: int

    def __init__(self, door_progress_cap: float = 1.0):
        self.door_progress_cap = float(door_progress_cap)
        mj_model = mujoco.MjModel.from_xml_string(build_scene(self.n_doors, self.n_boxes))
        super().__init__(mj_model, n_frames=N_FRAMES)
        qadr = lambda name: int(mj_model.jnt_qposadr[mj_model.joint(name).id])
        vadr = lambda name: int(mj_model.jnt_dofadr[mj_model.joint(name).id])
        self._fingers_q = jnp.array([qadr("finger_l"), qadr("finger_r")])
        self._fingers_v = jnp.array([vadr("finger_l"), vadr("finger_r")])
        self._hinge_q = jnp.array([qadr(f"door{i}") for i in range(self.n_doors)], jnp.int32)
        self._box_q = jnp.array([qadr(f"box{j}") for j in range(self.n_boxes)], jnp.int32)
        # The door frames are static bodies, moved per task through the model's body_pos: MJX places
        # mocap bodies after the kinematic tree, so a hinged door cannot hang on a mocap frame.
        self._door_bodies = jnp.array([mj_model.body(f"door{i}_frame").id for i in range(self.n_doors)], jnp.int32)

    def physics_model(self, task: GripperTask) -> mjx.Model:
        """The scene with its door frames at ``task.door_pos`` (each door's hinge, panel and handle
        follow their frame); without doors, the shared model."""
        if self.n_doors == 0:
            return self.mjx_model
        body_pos = self.mjx_model.body_pos.at[self._door_bodies].set(task.door_pos)
        return self.mjx_model.replace(body_pos=body_pos)

    # ---- scene readouts (pure functions of the physics state) --------------------------------
    def gripper_pos(self, data: mjx.Data) -> jax.Array:
        """The grasp centre [3] (the hand's slide joints are world coordinates)."""
        return data.qpos[:3]

    def effector(self, obs: jax.Array) -> jax.Array:
        """The grasp centre ``[..., 3]``: the observation's first three entries, rescaled."""
        return obs[..., :3] / OBS_SCALE

    def obs_objects(self, obs: jax.Array) -> jax.Array:
        """Handle and box centres ``[..., n_doors + n_boxes, 3]`` (m), read back from the observation."""
        n = self.n_doors + self.n_boxes
        return obs[..., 8 : 8 + 3 * n].reshape(obs.shape[:-1] + (n, 3)) / OBS_SCALE

    def obs_closure(self, obs: jax.Array) -> jax.Array:
        """The fingers' closure ``[...]`` (m, as ``closure``), read back from the observation."""
        return obs[..., 6] * FINGER_TRAVEL

    def closure(self, data: mjx.Data) -> jax.Array:
        """Mean finger travel from fully open [] (m); ``FINGER_TRAVEL`` is fully closed."""
        return jnp.mean(data.qpos[self._fingers_q])

    def door_angles(self, data: mjx.Data) -> jax.Array:
        return data.qpos[self._hinge_q]

    def handle_pos(self, data: mjx.Data, task: GripperTask) -> jax.Array:
        """Handle bar centres [n_doors, 3], exact for the current joint positions."""
        offset = jnp.broadcast_to(jnp.array(HANDLE_OFFSET), (self.n_doors, 3))
        return task.door_pos + _rot_open(offset, self.door_angles(data))

    def handle_closed(self, task: GripperTask) -> jax.Array:
        """Handle bar centres [n_doors, 3] with every door of ``task`` closed."""
        return task.door_pos + jnp.array(HANDLE_OFFSET)

    def box_pos(self, data: mjx.Data) -> jax.Array:
        """Box centres [n_boxes, 3]."""
        return data.qpos[self._box_q[:, None] + jnp.arange(3)]

    def box_goal(self, task: GripperTask) -> jax.Array:
        """Each box's goal location [n_boxes, 3]: LIFT straight above its start."""
        return task.box_pos + jnp.array([0.0, 0.0, LIFT])

    def box_in_hand(self, data: mjx.Data) -> jax.Array:
        """[n_boxes] bool: the box is between the fingers, which are closed on it."""
        rel = self.box_pos(data) - self.gripper_pos(data)
        q = self.closure(data)
        squeezing = (q > CLOSURE_ON_BOX - BOX_SQUEEZE[0]) & (q < CLOSURE_ON_BOX + BOX_SQUEEZE[1])
        between = (
            (jnp.abs(rel[:, 0]) < 0.012)
            & (jnp.abs(rel[:, 1]) < BOX_HALF + FINGER_HALF)
            & (jnp.abs(rel[:, 2]) < BOX_HALF)
        )
        return squeezing & between

    def fingers_open(self, data: mjx.Data) -> jax.Array:
        return self.closure(data) < FINGERS_OPEN

    def fingers_still(self, data: mjx.Data) -> jax.Array:
        return jnp.abs(jnp.mean(data.qvel[self._fingers_v])) < FINGERS_STILL

    def handle_in_hand(self, data: mjx.Data, task: GripperTask) -> jax.Array:
        """[n_doors] bool: the handle bar is between the fingers, which are closed on it."""
        rel = self.handle_pos(data, task) - self.gripper_pos(data)
        q = self.closure(data)
        squeezing = (q > CLOSURE_ON_BAR - 0.004) & (q < FINGER_TRAVEL - 0.003)
        between = (
            (jnp.abs(rel[:, 0]) < 0.012)
            & (jnp.abs(rel[:, 1]) < HANDLE_RADIUS + FINGER_HALF)
            & (jnp.abs(rel[:, 2]) < HANDLE_HALF)
        )
        return squeezing & between

    # ---- the task distribution ---------------------------------------------------------------
    def sample_task(self, key: jax.Array) -> GripperTask:
        # Split 5 ways: the first four keys are those of a 4-way split, so box tasks are unchanged.
        key_perm, key_x, key_y, key_goal, key_doors = jax.random.split(key, 5)
        columns = jax.random.permutation(key_perm, jnp.array(BOX_COLUMNS))[: self.n_boxes]
        box_x = columns + jax.random.uniform(key_x, (self.n_boxes,), minval=-BOX_JITTER_X, maxval=BOX_JITTER_X)
        box_y = jax.random.uniform(key_y, (self.n_boxes,), minval=BOX_Y[0], maxval=BOX_Y[1])
        box_pos = jnp.stack([box_x, box_y, jnp.full((self.n_boxes,), BOX_HALF - BOX_SINK)], -1)
        goal_idx = jax.random.randint(key_goal, (), 0, self.n_doors + self.n_boxes)
        return GripperTask(door_pos=door_layout(key_doors, self.n_doors), box_pos=box_pos, goal_idx=goal_idx)

    def init_data(self, key: jax.Array, task: GripperTask) -> mjx.Data:
        data = mjx.make_data(self.mjx_model)
        hand = jax.random.uniform(key, (3,), minval=jnp.array(START_LOW), maxval=jnp.array(START_HIGH))
        qpos = data.qpos.at[:3].set(hand)
        unit_quat = jnp.array([1.0, 0.0, 0.0, 0.0])
        box_qpos = jnp.concatenate([task.box_pos, jnp.broadcast_to(unit_quat, (self.n_boxes, 4))], -1)
        qpos = qpos.at[self._box_q[:, None] + jnp.arange(7)].set(box_qpos)
        data = data.replace(qpos=qpos)
        return mjx.forward(self.physics_model(task), data)

    # ---- observation, reward, success --------------------------------------------------------
    def observe(self, data: mjx.Data, task: GripperTask) -> jax.Array:
        pos = self.gripper_pos(data)
        objects = jnp.concatenate([self.handle_pos(data, task), self.box_pos(data)])  # [n_doors + n_boxes, 3]
        finger = jnp.stack([self.closure(data) / FINGER_TRAVEL, jnp.mean(data.qvel[self._fingers_v]) / MAX_SPEED])
        return jnp.concatenate(
            [
                OBS_SCALE * pos,
                data.qvel[:3] / MAX_SPEED,
                finger,
                OBS_SCALE * objects.ravel(),
                OBS_SCALE * (objects - pos).ravel(),
            ]
        )

    def _door_goal(self, task: GripperTask) -> jax.Array:
        return jnp.clip(task.goal_idx, 0, max(self.n_doors - 1, 0))

    def _box_goal(self, task: GripperTask) -> jax.Array:
        return jnp.clip(task.goal_idx - self.n_doors, 0, max(self.n_boxes - 1, 0))

    def _is_door_task(self, task: GripperTask) -> jax.Array:
        return task.goal_idx < self.n_doors

    def _select(self, task: GripperTask, door_value, box_value):
        """Picks the door or the box version of a quantity for ``task`` (static when one is absent)."""
        if self.n_boxes == 0:
            return door_value()
        if self.n_doors == 0:
            return box_value()
        return jnp.where(self._is_door_task(task), door_value(), box_value())

    def handle_displacement(self, data: mjx.Data, task: GripperTask) -> jax.Array:
        """[n_doors] distance of each handle from its closed position (m)."""
        return jnp.linalg.norm(self.handle_pos(data, task) - self.handle_closed(task), axis=-1)

    def box_held(self, data: mjx.Data) -> jax.Array:
        """[n_boxes] bool: in hand and off the table."""
        return self.box_in_hand(data) & (self.box_pos(data)[:, 2] > BOX_HALF + 0.01)

    def is_success(self, data: mjx.Data, task: GripperTask) -> jax.Array:
        def door():
            return self.handle_displacement(data, task)[self._door_goal(task)] >= DOOR_SUCCESS

        return self._select(task, door, lambda: self.box_placed(data, task))

    def box_placed(self, data: mjx.Data, task: GripperTask) -> jax.Array:
        """The goal box held within PICK_RADIUS of its goal location: a box task's success."""
        j = self._box_goal(task)
        close = jnp.linalg.norm(self.box_pos(data)[j] - self.box_goal(task)[j]) < PICK_RADIUS
        return self.box_held(data)[j] & close

    def reward(self, data: mjx.Data, action: jax.Array, task: GripperTask) -> jax.Array:
        """Reach the goal object (minus the distance to it, m), plus task progress: the door's
        opening as a fraction of the success threshold (capped at ``door_progress_cap``, 1 unless the
        family was made with another, weight 2), or for a box, minus
        its distance to the goal location, plus 0.5 while it is held and PLACED_BONUS more while it is
        held within PICK_RADIUS of it (success): the distance alone pays 1 cm of precision 0.01 a
        step, which PPO's noise drowns, so pick policies lifted the box past its goal (README)."""
        pos = self.gripper_pos(data)

        def door():
            i = self._door_goal(task)
            reach = jnp.linalg.norm(self.handle_pos(data, task)[i] - pos)
            progress = jnp.minimum(self.handle_displacement(data, task)[i] / DOOR_SUCCESS, self.door_progress_cap)
            return -reach + 2.0 * progress

        def box():
            j = self._box_goal(task)
            box = self.box_pos(data)[j]
            reach = jnp.linalg.norm(box - pos)
            place = jnp.linalg.norm(box - self.box_goal(task)[j])
            return -reach - place + 0.5 * self.box_held(data)[j] + PLACED_BONUS * self.box_placed(data, task)

        return self._select(task, door, box)

    # ---- scripted behaviour --------------------------------------------------------------------
    def _door_expert(self, data: mjx.Data, task: GripperTask, i: jax.Array, aim_offset: jax.Array) -> jax.Array:
        """Approach handle ``i`` from the front, close on it, pull it along its arc to 70 deg."""
        pos = self.gripper_pos(data)
        handle = self.handle_pos(data, task)[i]
        aim = handle + aim_offset
        err = aim - pos
        grasped = self.handle_in_hand(data, task)[i]
        near = jnp.linalg.norm(err) < NEAR
        lined_up = (jnp.abs(err[0]) < LANE) & (jnp.abs(err[2]) < LANE) & (err[1] > -LANE)
        in_lane = lined_up & (near | self.fingers_open(data))
        approach = jnp.where(in_lane, aim, aim - jnp.array([0.0, PRE_GRASP, 0.0]))
        radius = handle[:2] - task.door_pos[i, :2]
        tangent = jnp.array([radius[1], -radius[0], 0.0]) / jnp.linalg.norm(radius)
        opening = self.door_angles(data)[i] < DOOR_OPEN_ANGLE
        pull = aim + jnp.where(opening, PULL_LEAD, 0.0) * tangent
        return self._grasp_action(data, grasped, near, pull, approach)

    def _box_expert(self, data: mjx.Data, task: GripperTask, j: jax.Array, aim_offset: jax.Array) -> jax.Array:
        """Move above box ``j`` at a safe height, descend, close on it, lift it to its goal."""
        pos = self.gripper_pos(data)
        box = self.box_pos(data)[j]
        grasp = box + aim_offset
        err = grasp - pos
        grasped = self.box_in_hand(data)[j]
        near = jnp.linalg.norm(err) < NEAR
        # Descend only with open fingers (or while closing at the grasp point): closed fingers
        # would land on the box's top and pin it.
        above = (jnp.linalg.norm(err[:2]) < LANE) & (near | self.fingers_open(data))
        approach = jnp.where(above, grasp, grasp.at[2].set(jnp.maximum(grasp[2], SAFE_Z)))
        # Carrying, steer the box (not the hand) onto the goal: the grasp point sits off its centre.
        carry = pos + self.box_goal(task)[j] + aim_offset - box
        # The hand's velocity servo sags under the box's weight by weight / kv: command it away.
        lift = jnp.array([0.0, 0.0, BOX_MASS * GRAVITY / HAND_KV])
        return self._grasp_action(data, grasped, near, carry, approach, lift)

    def _grasp_action(self, data, grasped, near, carry_target, approach_target, carry_feedforward=0.0):
        """The experts' shared grasp logic [4]: close when near the grasp point or once grasped;
        once grasped, wait for the fingers to settle, then carry (at most ``CARRY_SPEED``)."""
        pos = self.gripper_pos(data)
        settled = grasped & self.fingers_still(data)
        target = jnp.where(settled, carry_target, jnp.where(grasped, pos, approach_target))
        grip = jnp.where(grasped | near, 1.0, -1.0)
        feedforward = jnp.where(grasped, 1.0, 0.0) * jnp.asarray(carry_feedforward)
        return _velocity_action(target, pos, grip, jnp.where(grasped, CARRY_SPEED, MAX_SPEED), feedforward)

    def expert(self, state, task: GripperTask, aim_offset: jax.Array) -> jax.Array:
        """The scripted expert's action [4]; ``aim_offset`` [3] shifts every point it aims at."""
        data = state.pipeline_state
        return self._select(
            task,
            lambda: self._door_expert(data, task, self._door_goal(task), aim_offset),
            lambda: self._box_expert(data, task, self._box_goal(task), aim_offset),
        )

    def gesture(self, state, task: GripperTask, aim_offset: jax.Array) -> jax.Array:
        """Points at the goal without doing the task [4]: hovers, fingers open, ``PRE_GRASP`` in
        front of the goal door's handle, or ``GESTURE_ABOVE`` above the goal box's top face."""
        data = state.pipeline_state
        pos = self.gripper_pos(data)

        def door():
            return self.handle_pos(data, task)[self._door_goal(task)] - jnp.array([0.0, PRE_GRASP, 0.0])

        def box():
            return self.box_pos(data)[self._box_goal(task)] + jnp.array([0.0, 0.0, BOX_HALF + GESTURE_ABOVE])

        return _velocity_action(self._select(task, door, box) + aim_offset, pos, jnp.array(-1.0))


class Door(GripperFamily):
    name = "door"
    n_doors = N_DOORS
    n_boxes = 0


class Pick(GripperFamily):
    name = "pick"
    n_doors = 0
    n_boxes = N_BOXES


class Mixed(GripperFamily):
    name = "mixed"
    n_doors = N_DOORS
    n_boxes = N_BOXES
