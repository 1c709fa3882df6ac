"""The task-family interface: a Brax env over an MJX model whose task is a pytree.

A family is constructed once (its MJX model is a constant); everything after ``__init__`` is a
pure function of its arguments, so ``reset`` and ``step`` can be jitted and vmapped over a batch
of tasks and of environments.  The task is kept in ``state.info["task"]`` so that ``step`` needs
nothing else, and so that a family is also a plain single-task-distribution Brax env: ``reset(rng)`` draws the task
itself (DESIGN's task-sampling wrapper), and ``brax.training.agents.ppo`` can learn it from scratch.
"""

from __future__ import annotations

import abc
import functools
from dataclasses import dataclass
from typing import Any

import jax
import jax.numpy as jnp
import mujoco
from brax.envs.base import Env, State
from flax import struct
from mujoco import mjx

Task = Any  # a flax.struct.dataclass of arrays, family specific


@struct.dataclass
class TargetsTask:
    """A goal among several targets: the 2D families' task."""

    targets: jax.Array  # [n_targets, dim] target positions (m), in observation slot order
    goal_idx: jax.Array  # [] int32, which slot is the goal

    @property
    def goal(self) -> jax.Array:
        return self.targets[self.goal_idx]


@dataclass(frozen=True)
class SlotLayout:
    """Where each target's entries sit in a family's observation, for the slots policy.

    ``inputs[i]``: the observation indices slot ``i``'s action MLP sees (the common entries, then
    that target's own); ``keys[i]``: those its score sees (the target's position).  Every slot
    has the same number of each, in the same order, so one MLP serves all slots.
    """

    inputs: tuple[tuple[int, ...], ...]
    keys: tuple[tuple[int, ...], ...]

    @property
    def input_sizes(self) -> tuple[int, int]:
        return len(self.inputs[0]), len(self.keys[0])


def targets_layout(obs_size: int, n_targets: int, dim: int) -> SlotLayout:
    """The layout of an observation that ends with the targets' positions, then the deltas to
    them (``[common..., targets [n, dim], deltas [n, dim]]``, as the 2D families observe)."""
    first_target = obs_size - 2 * n_targets * dim
    common = tuple(range(first_target))
    target = lambda i: tuple(range(first_target + i * dim, first_target + (i + 1) * dim))
    delta = lambda i: tuple(j + n_targets * dim for j in target(i))
    return SlotLayout(inputs=tuple(common + target(i) + delta(i) for i in range(n_targets)),
                      keys=tuple(target(i) for i in range(n_targets)))


def velocity_servo(joint: str, gain: float, max_speed: float) -> str:
    """MJCF for a velocity servo on ``joint``: force = gain * (max_speed * ctrl - qvel)."""
    return (f'<general joint="{joint}" ctrlrange="-1 1" ctrllimited="true" gainprm="{gain * max_speed}" '
            f'biastype="affine" biasprm="0 0 {-gain}"/>')


def planar_scene(model: str, robot: str, marker_geom: str, marker_z: float, servos: list[str]) -> str:
    """MJCF of a 2D family: contact-free, 0.02 s implicitfast steps, a floor, the ``robot`` body
    XML, two target markers (goal colour first; placed per task at reset) and its servos."""
    markers = "\n".join(mocap_marker(f"target{i}", f"{x} 0 {marker_z}", marker_geom, rgba)
                         for i, (x, rgba) in enumerate(((0.1, "0.8 0.2 0.2 0.6"), (-0.1, "0.5 0.5 0.5 0.6"))))
    return f"""
<mujoco model="{model}">
  <option timestep="0.02" integrator="implicitfast"><flag contact="disable"/></option>
  <worldbody>
    <light pos="0 0 1.5"/>
    <geom name="floor" type="plane" size="0.3 0.3 0.01" rgba="0.9 0.9 0.9 1"/>
    {robot}
    {markers}
  </worldbody>
  <actuator>{"".join(servos)}</actuator>
</mujoco>
"""


def on_plane(xy: jax.Array, z: float) -> jax.Array:
    """Planar positions ``[..., 2]`` at height ``z``: ``[..., 3]``."""
    return jnp.concatenate([xy, jnp.full((*xy.shape[:-1], 1), z, xy.dtype)], axis=-1)


def mocap_marker(name: str, pos: str, geom: str, rgba: str) -> str:
    """MJCF for a collision-free mocap body that shows a target in renders."""
    return (f'<body name="{name}" mocap="true" pos="{pos}"><geom {geom} rgba="{rgba}" contype="0" '
            f'conaffinity="0"/></body>')


class TaskFamily(Env, abc.ABC):
    """A distribution of tasks over one MJX scene.

    Subclasses set ``name``, ``horizon``, ``goal_dim`` and build ``self.mj_model`` /
    ``self.mjx_model`` in ``__init__``, and implement the abstract methods below.  A family whose
    tasks change the scene itself (not only its initial state) overrides ``physics_model``.
    """

    name: str
    horizon: int
    n_frames: int = 1

    @property
    def slot_layout(self) -> SlotLayout | None:
        """Where the observation lists its targets (for ``--policy slots``); None: it does not."""
        return None

    def __init__(self, mj_model: mujoco.MjModel, n_frames: int):
        self.mj_model = mj_model
        self.mjx_model = mjx.put_model(mj_model)
        self.n_frames = n_frames

    # ---- the task distribution -------------------------------------------------------------
    def physics_model(self, task: Task) -> mjx.Model:
        """The MJX model that simulates ``task``: the family's shared model unless a subclass
        moves bodies per task.  Under ``vmap`` over tasks only the fields it replaces are batched."""
        return self.mjx_model

    @abc.abstractmethod
    def sample_task(self, key: jax.Array) -> Task:
        """Draws one task (goal index, object positions, ...)."""

    @abc.abstractmethod
    def init_data(self, key: jax.Array, task: Task) -> mjx.Data:
        """The physics state at the start of an episode of ``task``."""

    @abc.abstractmethod
    def observe(self, data: mjx.Data, task: Task) -> jax.Array:
        """The observation ``[obs_size]``; it never reveals which object is the goal."""

    @abc.abstractmethod
    def reward(self, data: mjx.Data, action: jax.Array, task: Task) -> jax.Array:
        """The scalar reward after ``action``; seen only by the meta-objective."""

    @abc.abstractmethod
    def is_success(self, data: mjx.Data, task: Task) -> jax.Array:
        """Whether ``task`` is achieved in ``data`` (a bool scalar)."""

    @abc.abstractmethod
    def expert(self, state: State, task: Task, aim_offset: jax.Array) -> jax.Array:
        """A scripted expert's action.  ``aim_offset`` ([goal_dim]) shifts where it aims."""

    expert_has_gain: bool = False
    """True where ``expert`` also takes ``gain``, a multiplier on its feedback gain (a dataset's
    ``expert_gain``)"""

    def effector(self, obs: jax.Array) -> jax.Array:
        """Where the end effector is in observations ``[..., obs]``: world positions ``[..., 3]`` (m).
        Optional: videos draw a demonstration's path with it (and skip the path without it)."""
        raise NotImplementedError(f"{self.name} does not say where its end effector is in an observation")

    # ---- Brax env API --------------------------------------------------------------------
    def reset_to_task(self, key: jax.Array, task: Task) -> State:
        """Starts an episode of ``task`` (DESIGN's ``reset(key, task)``)."""
        data = self.init_data(key, task)
        zero = jnp.zeros(())
        return State(
            pipeline_state=data,
            obs=self.observe(data, task),
            reward=zero,
            done=zero,
            metrics={"success": zero},
            info={"task": task, "t": jnp.zeros((), jnp.int32)},
        )

    def reset(self, rng: jax.Array) -> State:
        """Brax's ``reset``: samples a task, then starts an episode of it."""
        key_task, key_init = jax.random.split(rng)
        return self.reset_to_task(key_init, self.sample_task(key_task))

    def step(self, state: State, action: jax.Array) -> State:
        task = state.info["task"]
        ctrl = jnp.clip(action, -1.0, 1.0)
        data = state.pipeline_state.replace(ctrl=ctrl)
        model = self.physics_model(task)
        data = jax.lax.fori_loop(0, self.n_frames, lambda _, d: mjx.step(model, d), data)
        t = state.info["t"] + 1
        success = self.is_success(data, task).astype(jnp.float32)
        return state.replace(
            pipeline_state=data,
            obs=self.observe(data, task),
            reward=self.reward(data, ctrl, task),
            done=(t >= self.horizon).astype(jnp.float32),
            metrics={"success": success},
            info={**state.info, "t": t},
        )

    def success(self, state: State) -> jax.Array:
        """Whether the episode's task is achieved in ``state``."""
        return self.is_success(state.pipeline_state, state.info["task"])

    @functools.cached_property
    def observation_size(self) -> int:
        """Traced from a reset once per family (about 1 s for point_nav, 4 s for the gripper scenes)."""
        task = self.sample_task(jax.random.PRNGKey(0))
        return int(jax.eval_shape(lambda: self.reset_to_task(jax.random.PRNGKey(0), task)).obs.shape[-1])

    @property
    def action_size(self) -> int:
        return int(self.mj_model.nu)

    @property
    def backend(self) -> str:
        return "mjx"

    @property
    def dt(self) -> float:
        return float(self.mj_model.opt.timestep) * self.n_frames

