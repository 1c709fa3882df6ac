"""Episodes of a policy in one task: ``lax.scan`` over time, ``vmap`` over parallel envs."""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp
from flax import struct

from leafjax.networks import gaussian_log_prob
from tasks.base import TaskFamily


@struct.dataclass
class Trajectory:
    """Time-major episodes of one task: ``[T, E, ...]``."""

    obs: jax.Array  # [T, E, obs] observation before each action
    actions: jax.Array  # [T, E, act] sampled (unclipped) actions
    logp: jax.Array  # [T, E] log-prob of the actions when sampled
    rewards: jax.Array  # [T, E]
    success: jax.Array  # [E] task achieved at the end of the episode


def rollout(
    family: TaskFamily,
    policy_mean: Callable,
    theta,
    task,
    key: jax.Array,
    n_envs: int,
    deterministic: bool = False,
) -> Trajectory:
    """``n_envs`` episodes of ``pi_theta`` in ``task``; no gradient flows through the physics."""
    theta = jax.lax.stop_gradient(theta)
    key_reset, key_act = jax.random.split(key)
    states = jax.vmap(family.reset_to_task, (0, None))(jax.random.split(key_reset, n_envs), task)
    log_std = theta["log_std"]

    def body(states, key_t):
        mean = policy_mean(theta, states.obs)
        noise = jax.random.normal(key_t, mean.shape)
        action = mean if deterministic else mean + jnp.exp(log_std) * noise
        logp = gaussian_log_prob(mean, log_std, action)
        next_states = jax.vmap(family.step)(states, action)
        return next_states, (states.obs, action, logp, next_states.reward)

    final, (obs, actions, logp, rewards) = jax.lax.scan(body, states, jax.random.split(key_act, family.horizon))
    return Trajectory(obs=obs, actions=actions, logp=logp, rewards=rewards, success=jax.vmap(family.success)(final))
