"""The Gaussian MLP policy as pure functions over a plain parameter pytree.

``theta = {"mlp": flax params, "log_std": [act]}``: the mean is a tanh MLP of the observation
and the standard deviation is state independent, ``exp(log_std(theta))`` with the log-std clipped
to ``LOG_STD_BOUNDS``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp


class MLP(nn.Module):
    """tanh MLP; the last layer's kernel is scaled by ``out_scale`` (small, so pi starts near 0)."""

    hidden: Sequence[int]
    out: int
    out_scale: float = 1.0

    @nn.compact
    def __call__(self, x):
        for width in self.hidden:
            x = jnp.tanh(nn.Dense(width)(x))
        init = nn.initializers.variance_scaling(self.out_scale**2, "fan_in", "truncated_normal")
        return nn.Dense(self.out, kernel_init=init)(x)


def policy_module(act_size: int, hidden: Sequence[int], mean_init_scale: float) -> MLP:
    return MLP(hidden=tuple(hidden), out=act_size, out_scale=mean_init_scale)


def init_policy(key, obs_size: int, act_size: int, hidden, mean_init_scale: float, init_log_std: float):
    mlp = policy_module(act_size, hidden, mean_init_scale).init(key, jnp.zeros((obs_size,)))
    return {"mlp": mlp, "log_std": jnp.full((act_size,), init_log_std, jnp.float32)}


# Actions live in [-1, 1], so a standard deviation above 1 only saturates them: past it, more noise
# explores nothing new.  Unbounded, door-gesture leaf-metric seed 0 drifted to log-std ~2.2 (entropy
# 14) with no success in 330 iterations.  The clip's gradient is zero outside, so the bound holds.
LOG_STD_BOUNDS = (-5.0, 0.0)


def log_std(theta) -> jax.Array:
    """The policy's log-std ``[act]``, clipped to ``LOG_STD_BOUNDS``: use this, never ``theta["log_std"]``."""
    return jnp.clip(theta["log_std"], *LOG_STD_BOUNDS)


def make_policy(act_size: int, hidden, mean_init_scale: float, mask_obs=()):
    """Returns ``mean(theta, obs [..., obs]) -> [..., act]``; ``mask_obs`` dims are zeroed first."""
    module = policy_module(act_size, hidden, mean_init_scale)
    if not mask_obs:
        return lambda theta, obs: module.apply(theta["mlp"], obs)
    hidden_dims = jnp.asarray(mask_obs)
    return lambda theta, obs: module.apply(theta["mlp"], obs.at[..., hidden_dims].set(0.0))


def gaussian_log_prob(mean: jax.Array, log_std: jax.Array, action: jax.Array) -> jax.Array:
    """log N(action; mean, exp(log_std)^2), summed over the last axis: ``[...]``."""
    z = (action - mean) * jnp.exp(-log_std)
    return jnp.sum(-0.5 * z**2 - log_std - 0.5 * math.log(2 * math.pi), axis=-1)


def gaussian_entropy(log_std: jax.Array) -> jax.Array:
    """Entropy of a diagonal Gaussian with the given ``[act]`` log-std: a scalar."""
    return jnp.sum(log_std + 0.5 * math.log(2 * math.pi * math.e))
