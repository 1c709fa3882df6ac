"""Episodes of a policy in one task: ``lax.scan`` over time, ``vmap`` over parallel envs."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp
import numpy as np

from leafjax.networks import gaussian_log_prob
from leafjax.networks import log_std as policy_log_std
from leafjax.types import Trajectory

if TYPE_CHECKING:
    from tasks.base import TaskFamily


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
    return rollout_groups(family, policy_mean, (theta,), task, key, (n_envs,), deterministic)[0]


def rollout_groups(
    family: TaskFamily,
    policy_mean: Callable,
    thetas: Sequence,
    task,
    key: jax.Array,
    n_envs: Sequence[int],
    deterministic: bool = False,
) -> list[Trajectory]:
    """Episodes of several policies in ``task``, stepped together in one scan: ``n_envs[g]`` episodes
    of ``pi_{thetas[g]}`` for each group ``g``, one Trajectory each.

    One scan instead of one per policy: on a GPU a small batch of contact physics is bound by the
    per-step launch latency, so a second policy's episodes cost next to nothing when stepped with
    the first's (e.g. the train step's pre-adaptation episodes beside the adapted ones).
    """
    thetas = [jax.lax.stop_gradient(th) for th in thetas]
    bounds = np.cumsum((0, *n_envs))
    key_reset, key_act = jax.random.split(key)
    states = jax.vmap(family.reset_to_task, (0, None))(jax.random.split(key_reset, int(bounds[-1])), task)

    def group_means(obs):
        return jnp.concatenate([policy_mean(th, obs[a:b]) for th, a, b in zip(thetas, bounds[:-1], bounds[1:])])

    log_std = jnp.concatenate([jnp.broadcast_to(policy_log_std(th), (n, family.action_size))
                               for th, n in zip(thetas, n_envs)])

    def body(states, key_t):
        mean = group_means(states.obs)
        noise = jax.random.normal(key_t, mean.shape)
        action = mean if deterministic else mean + jnp.exp(log_std) * noise
        logp = gaussian_log_prob(mean, log_std, action)
        next_states = jax.vmap(family.step)(states, action)
        return next_states, (states.obs, action, logp, next_states.reward)

    final, (obs, actions, logp, rewards) = jax.lax.scan(body, states, jax.random.split(key_act, family.horizon))
    whole = Trajectory(obs=obs, actions=actions, logp=logp, rewards=rewards, success=jax.vmap(family.success)(final))
    return [_env_slice(whole, a, b) for a, b in zip(bounds[:-1], bounds[1:])]


def _env_slice(traj: Trajectory, a: int, b: int) -> Trajectory:
    """Episodes ``a:b`` of a time-major trajectory."""
    return Trajectory(obs=traj.obs[:, a:b], actions=traj.actions[:, a:b], logp=traj.logp[:, a:b],
                      rewards=traj.rewards[:, a:b], success=traj.success[a:b])
