"""A new task family in one file: ``slider``, a cart on a rail and three marks, one of them the goal.

docs/new_family.md walks through it.  It is real code: ``tests/test_new_family.py`` imports it,
registers it, steps it, records flawed demos of it and builds a learner for it.  To use it from the
commands, register it (``python -c "import examples.slider"`` is not enough: train.py and eval.py
look families up in ``tasks/registry.py``, so a family of the project gets a line there).

Observation (8, positions in units of ``OBS_SCALE`` per metre): the cart's position and velocity,
the three marks' positions in slot order and the cart's delta to each.  The goal's slot is random,
so only the demonstrations say which mark is the goal.  Action: the cart's commanded velocity in
[-1, 1] times ``MAX_SPEED``.  Reward: minus the distance to the goal.  Success: within 2 cm of
the goal at the end of the 40-step episode.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
from mujoco import mjx

from tasks.base import TargetsTask, TaskFamily, mocap_marker, on_plane, velocity_servo

HALF_LENGTH = 0.25  # m: marks and starts are uniform on [-0.25, 0.25]
MAX_SPEED = 0.3  # m/s at |action| = 1
SUCCESS_RADIUS = 0.02  # m
OBS_SCALE = 1.0 / HALF_LENGTH
N_MARKS = 3
EXPERT_GAIN = 3.0  # 1/s

# One slide joint with a velocity servo; the marks are mocap bodies (placed per task at reset) so
# that pictures show them.  Contacts are off: nothing touches anything.
_XML = f"""
<mujoco model="slider">
  <option timestep="0.02" integrator="implicitfast"><flag contact="disable"/></option>
  <worldbody>
    <light pos="0 0 1.5"/>
    <geom name="floor" type="plane" size="0.3 0.1 0.01" rgba="0.9 0.9 0.9 1"/>
    <geom name="rail" type="box" size="{HALF_LENGTH + 0.02} 0.003 0.002" pos="0 0 0.002" rgba="0.3 0.3 0.3 1"/>
    <body name="cart" pos="0 0 0.012">
      <joint name="x" type="slide" axis="1 0 0"/>
      <geom type="box" size="0.012 0.012 0.01" mass="0.1" rgba="0.2 0.4 0.9 1"/>
    </body>
    {"".join(mocap_marker(f"target{i}", f"{0.1 * (i - 1)} 0 0.005", 'type="sphere" size="0.015"', "0.5 0.5 0.5 0.6")
             for i in range(N_MARKS))}
  </worldbody>
  <actuator>{velocity_servo("x", 2.0, MAX_SPEED)}</actuator>
</mujoco>
"""


class Slider(TaskFamily):
    name = "slider"
    horizon = 40
    goal_dim = 1  # the goal is a position on the rail; a bias flaw shifts it by +-|bias|

    def __init__(self):
        super().__init__(mujoco.MjModel.from_xml_string(_XML), n_frames=5)

    def sample_task(self, key: jax.Array) -> TargetsTask:
        key_pos, key_goal = jax.random.split(key)
        marks = jax.random.uniform(key_pos, (N_MARKS, 1), minval=-HALF_LENGTH, maxval=HALF_LENGTH)
        return TargetsTask(targets=marks, goal_idx=jax.random.randint(key_goal, (), 0, N_MARKS))

    def init_data(self, key: jax.Array, task: TargetsTask) -> mjx.Data:
        qpos = jax.random.uniform(key, (1,), minval=-HALF_LENGTH, maxval=HALF_LENGTH)
        mocap = on_plane(jnp.concatenate([task.targets, jnp.zeros((N_MARKS, 1))], axis=-1), 0.005)
        data = mjx.make_data(self.mjx_model).replace(qpos=qpos, mocap_pos=mocap)
        return mjx.forward(self.mjx_model, data)

    def observe(self, data: mjx.Data, task: TargetsTask) -> jax.Array:
        marks = task.targets[:, 0]
        return OBS_SCALE * jnp.concatenate([data.qpos, data.qvel, marks, marks - data.qpos[0]])

    def goal_distance(self, data: mjx.Data, task: TargetsTask) -> jax.Array:
        return jnp.abs(data.qpos[0] - task.goal[0])

    def reward(self, data: mjx.Data, action: jax.Array, task: TargetsTask) -> jax.Array:
        return -self.goal_distance(data, task)

    def is_success(self, data: mjx.Data, task: TargetsTask) -> jax.Array:
        return self.goal_distance(data, task) < SUCCESS_RADIUS

    def expert(self, state, task: TargetsTask, aim_offset: jax.Array) -> jax.Array:
        """P-control on the error to ``goal + aim_offset``, saturated at full speed."""
        error = task.goal + aim_offset - state.pipeline_state.qpos
        return jnp.clip(EXPERT_GAIN * error / MAX_SPEED, -1.0, 1.0)

    def effector(self, obs: jax.Array) -> jax.Array:
        """The cart ``[..., 3]`` (videos draw demo paths with it)."""
        x = obs[..., :1] / OBS_SCALE
        return on_plane(jnp.concatenate([x, jnp.zeros_like(x)], axis=-1), 0.012)


def register() -> None:
    """Adds ``slider`` to the registry of this process (a project family gets a line there instead)."""
    from tasks.registry import FAMILIES

    FAMILIES["slider"] = (Slider, "a cart on a rail; stop at the goal among 3 marks (40 steps)")
