"""The Gaussian policy as pure functions over a plain parameter pytree.

``theta = {"mlp": flax params, "log_std": [act]}``: the mean is a tanh MLP of the observation
and the standard deviation is state independent, ``exp(log_std(theta))`` with the log-std clipped
to ``LOG_STD_BOUNDS``.

The ``slots`` policy (for families whose observation lists targets in slots, see
:class:`tasks.base.SlotLayout`) adds ``theta["score"]``: one MLP, shared by the slots, maps each
slot's input (the common part of the observation and that slot's own entries) to an action; a
second MLP scores each slot from its key entries (the target's position); the mean is the
softmax-weighted sum of the slots' actions.  Which target is the goal then lives in the scores,
which the inner loop can change without touching how the arm reaches a target.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp

MEAN_INIT_SCALE = 0.01  # scale of the policy mean head's (and the slot scorer's) initial weights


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


def score_module(hidden: Sequence[int], mean_init_scale: float) -> MLP:
    """The slots policy's scorer: one hidden layer as wide as the policy's first, one logit per
    slot, small at first (the slots start near equal).  It sees only a target's position, so one
    layer is enough, and it costs far less than a second copy of the policy MLP would."""
    return MLP(hidden=tuple(hidden[:1]), out=1, out_scale=mean_init_scale)


def init_policy(key, obs_size: int, act_size: int, hidden, mean_init_scale: float, init_log_std: float,
                layout=None):
    """theta for the MLP policy, or for the slots policy when ``layout`` (a SlotLayout) is given."""
    log_std = jnp.full((act_size,), init_log_std, jnp.float32)
    if layout is None:
        return {"mlp": policy_module(act_size, hidden, mean_init_scale).init(key, jnp.zeros((obs_size,))),
                "log_std": log_std}
    key_mlp, key_score = jax.random.split(key)
    slot_in, key_in = layout.input_sizes
    return {
        "mlp": policy_module(act_size, hidden, mean_init_scale).init(key_mlp, jnp.zeros((slot_in,))),
        "score": score_module(hidden, mean_init_scale).init(key_score, jnp.zeros((key_in,))),
        "log_std": log_std,
    }


# Actions live in [-1, 1], so a standard deviation above 1 only saturates them: past it, more noise
# explores nothing new.  Unbounded, door-gesture leaf-metric seed 0 drifted to log-std ~2.2 (entropy
# 14) with no success in 330 iterations.  The clip's gradient is zero outside, so the bound holds.
LOG_STD_BOUNDS = (-5.0, 0.0)


def log_std(theta) -> jax.Array:
    """The policy's log-std ``[act]``, clipped to ``LOG_STD_BOUNDS``: use this, never ``theta["log_std"]``."""
    return jnp.clip(theta["log_std"], *LOG_STD_BOUNDS)


def slot_weights(score_mlp: MLP, score_params, obs: jax.Array, layout) -> jax.Array:
    """The slots policy's softmax weights ``[..., n_slots]``."""
    keys = jnp.take(obs, jnp.asarray(layout.keys), axis=-1)  # [..., n_slots, key]
    return jax.nn.softmax(score_mlp.apply(score_params, keys)[..., 0], axis=-1)


def make_slot_weights(hidden, mean_init_scale: float, layout):
    """Returns ``weights(theta, obs [..., obs]) -> [..., n_slots]``, the slots policy's mixing weights."""
    scorer = score_module(hidden, mean_init_scale)
    return lambda theta, obs: slot_weights(scorer, theta["score"], obs, layout)


def make_policy(act_size: int, hidden, mean_init_scale: float, layout=None):
    """Returns ``mean(theta, obs [..., obs]) -> [..., act]``.

    With ``layout`` (a SlotLayout) the mean is the slots policy's (module docstring)."""
    module = policy_module(act_size, hidden, mean_init_scale)
    if layout is None:
        mean = lambda theta, obs: module.apply(theta["mlp"], obs)
    else:
        weights_of = make_slot_weights(hidden, mean_init_scale, layout)
        inputs = jnp.asarray(layout.inputs)  # [n_slots, slot_in]

        def mean(theta, obs):
            actions = module.apply(theta["mlp"], jnp.take(obs, inputs, axis=-1))  # [..., n_slots, act]
            weights = weights_of(theta, obs)
            return jnp.sum(weights[..., None] * actions, axis=-2)

    return mean


def gaussian_log_prob(mean: jax.Array, log_std: jax.Array, action: jax.Array) -> jax.Array:
    """log N(action; mean, exp(log_std)^2), summed over the last axis: ``[...]``."""
    z = (action - mean) * jnp.exp(-log_std)
    return jnp.sum(-0.5 * z**2 - log_std - 0.5 * math.log(2 * math.pi), axis=-1)


def gaussian_entropy(log_std: jax.Array) -> jax.Array:
    """Entropy of a diagonal Gaussian with the given ``[act]`` log-std: a scalar."""
    return jnp.sum(log_std + 0.5 * math.log(2 * math.pi * math.e))
