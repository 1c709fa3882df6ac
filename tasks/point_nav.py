"""``point_nav``: a point mass, a goal and a distractor drawn in a 40x40 cm box.

Observation (12, positions in units of ``OBS_SCALE`` per metre, so the box is [-1, 1]^2):
position, velocity, both target positions in slot order, and the deltas to each.  The goal's slot
is random, so nothing in the observation says which target is the goal.
Action: the commanded planar velocity in [-1, 1]^2, times ``MAX_SPEED`` m/s (a velocity servo).
Reward: minus the distance to the goal in metres.  Success: within 2 cm of the goal at the end of
the 50-step episode.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
from mujoco import mjx

from tasks.base import SlotLayout, TargetsTask, TaskFamily, on_plane, planar_scene, targets_layout, velocity_servo

HALF_WIDTH = 0.2  # m: targets and start positions are uniform in [-0.2, 0.2]^2
MAX_SPEED = 0.3  # m/s at |action| = 1
SUCCESS_RADIUS = 0.02  # m
OBS_SCALE = 1.0 / HALF_WIDTH
EXPERT_GAIN = 3.0  # 1/s: the expert commands velocity = gain * error
N_TARGETS = 2

# Velocity servo: force = k * (MAX_SPEED * ctrl - qvel), so the mass settles at MAX_SPEED * ctrl
# with a time constant of mass / k = 0.05 s.  No contacts are needed.  The targets are mocap
# bodies placed at reset so that renders show them.
_XML = planar_scene(
    "point_nav",
    """
    <body name="point" pos="0 0 0.01">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <geom type="sphere" size="0.01" mass="0.1" rgba="0.2 0.4 0.9 1"/>
    </body>
""",
    'type="sphere" size="0.02"',
    0.005,
    [velocity_servo("x", 2.0, MAX_SPEED), velocity_servo("y", 2.0, MAX_SPEED)],
)


PointNavTask = TargetsTask  # targets [2, 2]


class PointNav(TaskFamily):
    name = "point_nav"
    horizon = 50
    goal_dim = 2

    def __init__(self):
        super().__init__(mujoco.MjModel.from_xml_string(_XML), n_frames=5)

    @property
    def slot_layout(self) -> SlotLayout:
        return targets_layout(self.observation_size, N_TARGETS, 2)

    def sample_task(self, key: jax.Array) -> PointNavTask:
        key_pos, key_goal = jax.random.split(key)
        targets = jax.random.uniform(key_pos, (N_TARGETS, 2), minval=-HALF_WIDTH, maxval=HALF_WIDTH)
        return PointNavTask(targets=targets, goal_idx=jax.random.randint(key_goal, (), 0, N_TARGETS))

    def init_data(self, key: jax.Array, task: PointNavTask) -> mjx.Data:
        qpos = jax.random.uniform(key, (2,), minval=-HALF_WIDTH, maxval=HALF_WIDTH)
        mocap = jnp.concatenate([task.targets, jnp.full((N_TARGETS, 1), 0.005)], axis=-1)
        data = mjx.make_data(self.mjx_model).replace(qpos=qpos, mocap_pos=mocap)
        return mjx.forward(self.mjx_model, data)

    def observe(self, data: mjx.Data, task: PointNavTask) -> jax.Array:
        pos = data.qpos
        deltas = task.targets - pos
        return OBS_SCALE * jnp.concatenate([pos, data.qvel, task.targets.ravel(), deltas.ravel()])

    def goal_distance(self, data: mjx.Data, task: PointNavTask) -> jax.Array:
        return jnp.linalg.norm(data.qpos - task.goal)

    def reward(self, data: mjx.Data, action: jax.Array, task: PointNavTask) -> jax.Array:
        return -self.goal_distance(data, task)

    def is_success(self, data: mjx.Data, task: PointNavTask) -> jax.Array:
        return self.goal_distance(data, task) < SUCCESS_RADIUS

    def effector(self, obs: jax.Array) -> jax.Array:
        """The point's position ``[..., 3]``: the observation's first two entries, rescaled."""
        return on_plane(obs[..., :2] / OBS_SCALE, 0.01)

    expert_has_gain = True

    def expert(self, state, task: PointNavTask, aim_offset: jax.Array, gain: float = 1.0) -> jax.Array:
        """P-control on the position error to ``goal + aim_offset``; settles there and halts.
        ``gain`` scales ``EXPERT_GAIN``."""
        error = task.goal + aim_offset - state.pipeline_state.qpos
        return jnp.clip(gain * EXPERT_GAIN * error / MAX_SPEED, -1.0, 1.0)
