"""The pure pytree types every layer shares, and the small tree helpers over them.

Nothing here does I/O or knows a config: the core (networks, losses, adapt, ppo, rollout, meta)
imports this module and jax / flax / optax / numpy only.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class Demos:
    """Demonstrations of one or more tasks: leading axes [..., K demos, T steps]."""

    obs: jax.Array  # [..., K, T, obs]
    actions: jax.Array  # [..., K, T, act]
    mask: jax.Array  # [..., K, T] bool, False past a truncation


def moving_frames(demos: Demos, min_action: float) -> Demos:
    """``demos`` with the frames whose action norm is at most ``min_action`` masked out (0: as is).
    A demo with no such frame left gives the inner loss nothing: that inner step leaves theta be."""
    if min_action <= 0.0:
        return demos
    moving = jnp.linalg.norm(demos.actions, axis=-1) > min_action
    return demos.replace(mask=demos.mask & moving)


@struct.dataclass
class DemoSet:
    """Tasks with their demos, as stored in folds: leading axis N tasks."""

    task: object  # family Task pytree, leaves [N, ...]
    task_id: jax.Array  # [N] int, the task's index in the whole dataset
    demos: Demos  # leaves [N, K, T, ...]
    success: jax.Array  # [N, K] bool
    perfect: Demos  # [N, T, ...] a perfect demo of each task, for meta-imitation's outer loss

    @property
    def n_tasks(self) -> int:
        return int(self.task_id.shape[0])


@struct.dataclass
class Trajectory:
    """Time-major episodes of one task: ``[T, E, ...]``."""

    obs: jax.Array  # [T, E, obs] observation before each action
    actions: jax.Array  # [T, E, act] sampled (unclipped) actions
    logp: jax.Array  # [T, E] log-prob of the actions when sampled
    rewards: jax.Array  # [T, E]
    success: jax.Array  # [E] task achieved at the end of the episode


@struct.dataclass
class MetaParams:
    """Everything meta-learned: the initialisation, the inner rates and the loss parameters."""

    theta: Any  # policy parameters
    alpha: Any  # like theta, every leaf with a leading [inner_steps] axis
    phi: Any  # adaptation-loss parameters ({} for l2)


@struct.dataclass
class TrainState:
    params: MetaParams
    opt_state: Any
    key: jax.Array  # the run's key; iteration i uses fold_in(key, i)
    step: jax.Array  # [] int32, meta-iterations done


@struct.dataclass
class MetaBatch:
    """What one rollout batch leaves for the meta-updates; leading axis B tasks."""

    demos: Demos  # [B, K, T, ...]
    obs: jax.Array  # [B, T, E, obs]
    actions: jax.Array  # [B, T, E, act]
    logp_old: jax.Array  # [B, T, E]
    advantages: jax.Array  # [B, T, E]
    perfect: Demos  # [B, T, ...] held-out perfect demos (meta-imitation's outer objective)


def stack(trees):
    return jax.tree.map(lambda *xs: jnp.stack(xs), *trees)


def unstack(tree, n: int):
    return [jax.tree.map(lambda x, i=i: x[i], tree) for i in range(n)]
