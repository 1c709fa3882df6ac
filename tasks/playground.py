"""A MuJoCo Playground env as a task family: ``PlaygroundFamily(env, sample_task=..., place_task=..., ...)``.

Playground (``pip install -e ".[playground]"``, docs/playground.md) draws an episode's goal inside its
``reset(rng)``; a task family needs it as a pytree drawn apart from the start state, so the adapter is given:

- ``sample_task(key) -> Task``: which env parameters make a task (a target angle, a goal position ...);
- ``place_task(env, data, task) -> mjx.Data``: puts the task into a start state that ``env.reset`` made
  (mocap targets, say), so the observation is of this task;
- ``success(env, data, task) -> bool []`` and an ``expert(env, state, task, aim_offset) -> [act]``
  (scripted, or a trained policy's mean wrapped as one);
- optionally ``observe(env, data, task) -> [obs]`` and ``reward(env, data, action, task) -> []``: by default
  the env's own observation and reward functions. An observation that shows the goal (most suites' do)
  defeats the point of learning from demonstrations: pass one that leaves it out.

Stepping is the family's own (``TaskFamily.step``: ``mjx.step`` ``env.n_substeps`` times on the env's MJX
model, as Playground's ``mjx_env.step`` does), so rollouts stay inside leafjax's one jitted train step.
The env must use MJX's JAX implementation (``config_overrides={"impl": "jax"}``): the Warp one cannot be
traced into that step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import mujoco
from brax.envs.base import State
from mujoco import mjx

from tasks.base import Task, TaskFamily

PlaygroundEnv = Any  # a mujoco_playground MjxEnv

# Compatibility: playground 0.2.0's Reacher model builder picks ``spec.body`` or ``spec.find_body`` by comparing
# version strings ("3.17.0" >= "3.3.0" is False), so on mujoco 3.17, which dropped ``MjSpec.find_body``, it calls
# the missing method and ReacherEasy/ReacherHard fail to load.  ``MjSpec.body(name)`` is its replacement: alias it,
# only where the attribute is missing.
if not hasattr(mujoco.MjSpec, "find_body"):
    mujoco.MjSpec.find_body = mujoco.MjSpec.body


def _env_observation(env: PlaygroundEnv, data: mjx.Data, task: Task) -> jax.Array:
    return env._get_obs(data, {})  # the suite envs observe through this; pass observe= for one that reads its info


def _env_reward(env: PlaygroundEnv, data: mjx.Data, action: jax.Array, task: Task) -> jax.Array:
    return env._get_reward(data, action, {}, {})


class PlaygroundFamily(TaskFamily):
    """A task family over a Playground env; see the module docstring for what each callable does."""

    def __init__(
        self,
        env: PlaygroundEnv,
        *,
        name: str,
        horizon: int,
        goal_dim: int,
        sample_task: Callable[[jax.Array], Task],
        place_task: Callable[[PlaygroundEnv, mjx.Data, Task], mjx.Data],
        success: Callable[[PlaygroundEnv, mjx.Data, Task], jax.Array],
        expert: Callable[[PlaygroundEnv, State, Task, jax.Array], jax.Array],
        observe: Callable[[PlaygroundEnv, mjx.Data, Task], jax.Array] = _env_observation,
        reward: Callable[[PlaygroundEnv, mjx.Data, jax.Array, Task], jax.Array] = _env_reward,
    ):
        if env.mjx_model.impl != mjx.Impl.JAX:
            raise ValueError(f"{name}: the Playground env runs MJX's {env.mjx_model.impl.value} implementation; "
                             "load it with config_overrides={'impl': 'jax'} so its steps trace into jit")
        self.env = env
        self.name, self.horizon, self.goal_dim = name, horizon, goal_dim
        self.mj_model, self.mjx_model, self.n_frames = env.mj_model, env.mjx_model, env.n_substeps
        self._sample_task, self._place_task, self._success = sample_task, place_task, success
        self._expert, self._observe, self._reward = expert, observe, reward

    def sample_task(self, key: jax.Array) -> Task:
        return self._sample_task(key)

    def init_data(self, key: jax.Array, task: Task) -> mjx.Data:
        """The env's own start state (its reset's draws), with ``task`` placed in it."""
        data = self._place_task(self.env, self.env.reset(key).data, task)
        return mjx.forward(self.mjx_model, data)

    def observe(self, data: mjx.Data, task: Task) -> jax.Array:
        return self._observe(self.env, data, task)

    def reward(self, data: mjx.Data, action: jax.Array, task: Task) -> jax.Array:
        return self._reward(self.env, data, action, task)

    def is_success(self, data: mjx.Data, task: Task) -> jax.Array:
        return self._success(self.env, data, task)

    def expert(self, state: State, task: Task, aim_offset: jax.Array) -> jax.Array:
        return self._expert(self.env, state, task, aim_offset)
