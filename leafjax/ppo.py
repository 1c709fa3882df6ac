"""PPO pieces: GAE, the clipped surrogate, and the per-task linear feature baseline.

Arrays are time-major: ``[T, ...]`` with any batch axes after time.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

GAMMA = 0.995  # LeaF's discount factor
GAE_LAMBDA = 0.97  # GAE's lambda
CLIP = 0.2  # epsilon of the clipped surrogate: the policy ratio is clipped to [1 - CLIP, 1 + CLIP]
BASELINE_REG = 1e-3  # ridge coefficient of the per-task linear feature baseline


def gae(rewards: jax.Array, values: jax.Array, gamma: float, lam: float) -> tuple[jax.Array, jax.Array]:
    """Generalised advantage estimates for episodes that end after the last step.

    rewards, values: ``[T, ...]``; the value after the final step is 0 (a fixed horizon).
    Returns (advantages ``[T, ...]``, returns-to-go targets ``advantages + values``).
    """
    next_values = jnp.concatenate([values[1:], jnp.zeros_like(values[:1])])
    deltas = rewards + gamma * next_values - values

    def back(carry, delta):
        adv = delta + gamma * lam * carry
        return adv, adv

    _, adv = jax.lax.scan(back, jnp.zeros_like(deltas[0]), deltas, reverse=True)
    return adv, adv + values


def discounted_returns(rewards: jax.Array, gamma: float) -> jax.Array:
    """sum_{k>=t} gamma^(k-t) r_k along the leading time axis: ``[T, ...]``."""
    _, ret = jax.lax.scan(lambda c, r: (r + gamma * c,) * 2, jnp.zeros_like(rewards[0]), rewards, reverse=True)
    return ret


def clipped_surrogate(logp: jax.Array, logp_old: jax.Array, adv: jax.Array, clip: float) -> jax.Array:
    """PPO's clipped surrogate as a loss to minimise: -mean(min(r A, clip(r, 1-e, 1+e) A))."""
    ratio = jnp.exp(logp - logp_old)
    unclipped = ratio * adv
    clipped = jnp.clip(ratio, 1.0 - clip, 1.0 + clip) * adv
    return -jnp.mean(jnp.minimum(unclipped, clipped))


def baseline_features(obs: jax.Array, horizon: int) -> jax.Array:
    """rllab's linear-baseline features: [o, o^2, t, t^2, t^3, 1], ``[T, E, 2*obs+4]``."""
    t = jnp.arange(obs.shape[0], dtype=obs.dtype) / horizon
    t = jnp.broadcast_to(t[:, None, None], obs.shape[:2] + (1,))
    o = jnp.clip(obs, -10.0, 10.0)
    return jnp.concatenate([o, o**2, t, t**2, t**3, jnp.ones_like(t)], -1)


def linear_baseline(obs: jax.Array, returns: jax.Array, reg: float) -> jax.Array:
    """Values ``[T, E]`` of a ridge regression of ``returns`` ``[T, E]`` on the features of ``obs``.

    Fitted in closed form on one task's episodes; the reward is seen only by the meta-objective.
    """
    x = baseline_features(obs, obs.shape[0]).reshape(-1, 2 * obs.shape[-1] + 4)
    y = returns.reshape(-1)
    gram = x.T @ x
    eye = jnp.eye(gram.shape[0], dtype=gram.dtype)
    w = jnp.linalg.solve(gram + reg * (jnp.trace(gram) / gram.shape[0] + 1e-8) * eye, x.T @ y)
    return (x @ w).reshape(returns.shape)


def normalise(x: jax.Array) -> jax.Array:
    return (x - x.mean()) / (x.std() + 1e-8)
