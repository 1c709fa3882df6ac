"""The 3D gripper families ``door``, ``pick`` and ``mixed``, over one MJX scene (``tasks.gripper_scene``).

Task (``GripperTask``): the door layout, the boxes' start positions and ``goal_idx``:
``goal_idx < n_doors`` means "open door ``goal_idx``", otherwise "pick box ``goal_idx - n_doors``".
``door`` is (3 doors, 0 boxes), ``pick`` (0, 3), ``mixed`` (3, 3) with any of the six tasks.

Success: a door task when the goal handle has moved >= ``DOOR_SUCCESS`` (20 cm) from its closed
position; a pick task when the goal box is held between the closed fingers and within
``pick_radius`` (2 cm) of its goal location, which is ``LIFT`` (10 cm) straight above the box's
start.  The goal location follows from a rule that is the same for every slot, so it need not be
observed, and nothing about it identifies the goal box.  These thresholds and the reward's
settings are module constants, apart from the two that tests and experiments change: the family's
config (``GripperConfig``; ``default_config()``).

Observation (all positions times ``OBS_SCALE``, velocities over ``MAX_SPEED``, finger closure over
its travel), in this order: gripper position [3], gripper velocity [3], finger closure and its
rate [2], each handle's position [3 * n_doors], each box's position [3 * n_boxes], the deltas
object - gripper for each handle then each box [3 * (n_doors + n_boxes)].  Sizes: door 26, pick 26,
mixed 44.  Nothing in it depends on ``goal_idx``.

Action [4] in [-1, 1]: gripper velocity (x, y, z) times ``MAX_SPEED`` m/s, and the grip command
(-1 open ... +1 closed; a position servo on the mean finger closure).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
from mujoco import mjx

from tasks.gripper_scene import (
    BOX_COLUMNS,
    BOX_HALF,
    BOX_MASS,
    BOX_SQUEEZE,  # noqa: F401  (experiments/pick_grasp.py reads it here)
    CLOSURE_ON_BOX,  # noqa: F401  (experiments/pick_grasp.py reads it here)
    FINGER_TRAVEL,
    HAND_KV,
    MAX_SPEED,
    N_BOXES,
    N_DOORS,
    GripperScene,
    GripperTask,
    door_layout,
)

HORIZON = 100
OBS_SCALE = 5.0  # per metre: 20 cm units, the workspace is about [-2.5, 2.5]

# Boxes start at their resting height: the soft box-table contact holds a box this far (measured in
# MJX at these solver settings) into the table; starting higher would drop it at the first step.
BOX_SINK = 0.0004
BOX_JITTER_X = 0.05
BOX_Y = (-0.15, 0.05)
LIFT = 0.10  # m: goal location = start + LIFT * z

# Gripper start.
START_LOW = (-0.1, -0.25, 0.15)
START_HIGH = (0.1, -0.15, 0.2)

# ---- scripted expert -----------------------------------------------------------------------------
EXPERT_GAIN = 8.0  # 1/s: commanded velocity = gain * position error
PRE_GRASP = 0.08  # m: a door's handle is approached along +y from this far in front of it
LANE = 0.01  # m: x/z alignment with the handle before moving in along y
NEAR = 0.008  # m: close the fingers within this distance of the grasp point
DOOR_OPEN_ANGLE = math.radians(70)  # the expert pulls to here: handle displacement 0.26 m
PULL_LEAD = 0.04  # m: while pulling, aim this far ahead of the handle along its arc
GRAVITY = 9.81
CARRY_SPEED = 0.2  # m/s: at most this fast (per axis) with an object in hand, so it does not slip
SAFE_Z = 0.07  # m: grasp-centre height at which open fingers clear the boxes
GESTURE_ABOVE = 0.05  # m: the pick gesture hovers this far above the box's top face
DOOR_SUCCESS = 0.20  # m of goal-handle displacement at which a door task succeeds
PLACED_BONUS = 1.0  # box reward per step while the task's success holds


@dataclasses.dataclass(frozen=True)
class GripperConfig:
    """The gripper families' success thresholds and reward settings (MuJoCo Playground's
    ``default_config()``); frozen and hashable, so ``tasks.registry.make`` caches on it."""

    door_progress_cap: float = 1.25
    """the reward's door-progress term is paid up to this many times the success threshold ``DOOR_SUCCESS``"""
    pick_radius: float = 0.02
    """m: the held goal box within this of its goal location succeeds"""


# The default under its older name: experiments/pick_grasp.py reads it here.
PICK_RADIUS = GripperConfig.pick_radius


def _velocity_action(target, pos, grip, max_speed=MAX_SPEED, feedforward=0.0) -> jax.Array:
    """P-control towards ``target`` at most ``max_speed`` per axis, plus a ``feedforward``
    velocity [3], and the grip command: [4]."""
    vel = (jnp.clip(EXPERT_GAIN * (target - pos), -max_speed, max_speed) + feedforward) / MAX_SPEED
    return jnp.concatenate([vel, grip[None]])


class GripperFamily(GripperScene):
    """A gripper scene with ``n_doors`` doors and ``n_boxes`` boxes; tasks open one or pick one."""

    horizon = HORIZON
    goal_dim = 3

    @classmethod
    def default_config(cls) -> GripperConfig:
        return GripperConfig()

    def __init__(self, config: GripperConfig | None = None, **overrides):
        """``overrides``: fields of the config to replace (``door_progress_cap=1.0``)."""
        self.config = dataclasses.replace(config or self.default_config(), **overrides)
        super().__init__()

    @property
    def door_progress_cap(self) -> float:
        return self.config.door_progress_cap

    # ---- readouts of observations --------------------------------------------------------------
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

    def box_goal(self, task: GripperTask) -> jax.Array:
        """Each box's goal location [n_boxes, 3]: LIFT straight above its start."""
        return task.box_pos + jnp.array([0.0, 0.0, LIFT])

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

    def is_success(self, data: mjx.Data, task: GripperTask) -> jax.Array:
        def door():
            return self.handle_displacement(data, task)[self._door_goal(task)] >= DOOR_SUCCESS

        return self._select(task, door, lambda: self.box_placed(data, task))

    def box_placed(self, data: mjx.Data, task: GripperTask) -> jax.Array:
        """The goal box held within ``pick_radius`` of its goal location: a box task's success."""
        j = self._box_goal(task)
        close = jnp.linalg.norm(self.box_pos(data)[j] - self.box_goal(task)[j]) < self.config.pick_radius
        return self.box_held(data)[j] & close

    def reward(self, data: mjx.Data, action: jax.Array, task: GripperTask) -> jax.Array:
        """Reach the goal object (minus the distance to it, m), plus task progress: the door's
        opening as a fraction of ``DOOR_SUCCESS`` (capped at ``door_progress_cap``, weight 2), or for
        a box, minus its distance to the goal location, plus 0.5 while it is held and
        ``PLACED_BONUS`` more while it is held within ``pick_radius`` of it (success): the distance
        alone pays 1 cm of precision 0.01 a step, which PPO's noise drowns, so pick policies lifted
        the box past its goal (README)."""
        cfg = self.config
        pos = self.gripper_pos(data)

        def door():
            i = self._door_goal(task)
            reach = jnp.linalg.norm(self.handle_pos(data, task)[i] - pos)
            progress = jnp.minimum(self.handle_displacement(data, task)[i] / DOOR_SUCCESS, cfg.door_progress_cap)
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
