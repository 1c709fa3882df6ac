"""Adaptation losses L_phi(theta, demo): means over the valid demo steps.

Each loss is ``(init(key, obs_size, act_size, hidden) -> phi, value(phi, demo, mu) -> scalar)``
where ``mu`` ``[T, act]`` is the policy's mean action at the demo states, so that the inner
gradient reaches theta only through the policy.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import flax.linen as nn
import jax
import jax.numpy as jnp

from leafjax.types import Demos

LOSS_HIDDEN = 64  # hidden width of the learned adaptation losses (metric, critic and their linear-based kinds)


class AdaptationLoss(NamedTuple):
    init: Callable  # (key, obs_size, act_size, hidden) -> phi
    value: Callable  # (phi, demo [T, ...], mu [T, act]) -> scalar
    needs_actions: bool


def masked_mean(x: jax.Array, mask: jax.Array) -> jax.Array:
    """Mean of ``x`` ``[T]`` over the steps where ``mask`` ``[T]`` holds."""
    return jnp.sum(jnp.where(mask, x, 0.0)) / jnp.maximum(jnp.sum(mask), 1)


def l2_value(phi, demo: Demos, mu: jax.Array) -> jax.Array:
    """Behaviour cloning: mean_t |mu_t - a*_t|^2."""
    return masked_mean(jnp.sum((mu - demo.actions) ** 2, -1), demo.mask)


class _MetricNet(nn.Module):
    """The learned part of f_phi: MLP([s*, a*, mu]) ``[..., out]``, its last layer starting at 0."""

    hidden: int
    out: int

    @nn.compact
    def __call__(self, obs, actions, mu):
        x = jnp.concatenate([obs, actions, mu], -1)
        h = jnp.tanh(nn.Dense(self.hidden)(x))
        return nn.Dense(self.out, kernel_init=nn.initializers.zeros)(h)


def metric_init(key, obs_size: int, act_size: int, hidden: int):
    net = _MetricNet(hidden, act_size)
    return net.init(key, jnp.zeros((obs_size,)), jnp.zeros((act_size,)), jnp.zeros((act_size,)))


def metric_value(phi, demo: Demos, mu: jax.Array) -> jax.Array:
    """Learned action-target loss: mean_t |f_phi(s*_t, a*_t, mu_t)|^2, f_phi = base_t + MLP_t ``[T, act]``,
    the MLP 0 at init.

    The base is mu_t - a*_t (so the loss starts as ``l2``), or DAML's linear residual
    W [mu_t, s*_t] + b where ``phi`` holds one (``metric-linear``: it starts as ``linear`` with that
    W and b, e.g. a meta-imitation run's learned loss, as a warm start's does).
    """
    act_size = demo.actions.shape[-1]
    hidden = phi["params"]["Dense_0"]["kernel"].shape[-1]
    learned = _MetricNet(hidden, act_size).apply({"params": phi["params"]}, demo.obs, demo.actions, mu)
    base = linear_residual(phi["linear"], demo, mu) if "linear" in phi else mu - demo.actions
    return masked_mean(jnp.sum((base + learned) ** 2, -1), demo.mask)


class _CriticNet(nn.Module):
    """The learned part of Q_phi: a scalar MLP([s*, a*, mu]) whose last layer starts at 0."""

    hidden: int

    @nn.compact
    def __call__(self, obs, actions, mu):
        x = jnp.concatenate([obs, actions, mu], -1)
        h = jnp.tanh(nn.Dense(self.hidden)(x))
        h = jnp.tanh(nn.Dense(self.hidden)(h))
        return nn.Dense(1, kernel_init=nn.initializers.zeros)(h)[..., 0]


def critic_init(key, obs_size: int, act_size: int, hidden: int):
    return _CriticNet(hidden).init(key, jnp.zeros((obs_size,)), jnp.zeros((act_size,)), jnp.zeros((act_size,)))


def critic_value(phi, demo: Demos, mu: jax.Array) -> jax.Array:
    """Learned critic: mean_t Q_phi(s*_t, a*_t, mu_t) = base_t + MLP_t, the MLP 0 at init.

    The base is |mu_t - a*_t|^2 (so the loss starts as ``l2``), or DAML's linear loss
    |W [mu_t, s*_t] + b|^2 where ``phi`` holds one (``critic-linear``: it can start as a
    meta-imitation run's learned loss, as a warm start's does). Unlike ``metric`` (a squared residual,
    minimised where f_phi = 0) Q can shape the inner gradient in any direction, e.g. past a
    gesture's hovering point to the handle it points at.
    """
    hidden = phi["params"]["Dense_0"]["kernel"].shape[-1]
    learned = _CriticNet(hidden).apply({"params": phi["params"]}, demo.obs, demo.actions, mu)
    base = linear_terms(phi["linear"], demo, mu) if "linear" in phi else jnp.sum((mu - demo.actions) ** 2, -1)
    return masked_mean(base + learned, demo.mask)


def linear_init(key, obs_size: int, act_size: int, hidden: int):
    scale = 1.0 / jnp.sqrt(obs_size + act_size)
    return {"w": scale * jax.random.normal(key, (act_size, obs_size + act_size)), "b": jnp.zeros(act_size)}


def linear_residual(phi, demo: Demos, mu: jax.Array) -> jax.Array:
    """W [mu_t, s*_t] + b at each demo step, ``[T, act]``."""
    return jnp.concatenate([mu, demo.obs], -1) @ phi["w"].T + phi["b"]


def linear_terms(phi, demo: Demos, mu: jax.Array) -> jax.Array:
    """|W [mu_t, s*_t] + b|^2 at each demo step, ``[T]``."""
    return jnp.sum(linear_residual(phi, demo, mu) ** 2, -1)


def linear_value(phi, demo: Demos, mu: jax.Array) -> jax.Array:
    """DAML's learned linear loss over policy outputs and state: mean_t |W [mu_t, s*_t] + b|^2.

    It does not read the demo's actions (DAML learns from videos without them).
    """
    return masked_mean(linear_terms(phi, demo, mu), demo.mask)


def with_linear_base(init: Callable) -> Callable:
    """``init`` of a learned loss whose fixed part is DAML's linear loss (``phi["linear"]``, learned too):
    ``critic-linear``'s Q, ``metric-linear``'s residual; the values read ``"linear" in phi``."""

    def init_based(key, obs_size: int, act_size: int, hidden: int):
        key_net, key_linear = jax.random.split(key)
        return {**init(key_net, obs_size, act_size, hidden), "linear": linear_init(key_linear, obs_size, act_size, hidden)}

    return init_based


LOSSES: dict[str, AdaptationLoss] = {
    "l2": AdaptationLoss(init=lambda key, o, a, h: {}, value=l2_value, needs_actions=True),
    "metric": AdaptationLoss(init=metric_init, value=metric_value, needs_actions=True),
    "metric-linear": AdaptationLoss(init=with_linear_base(metric_init), value=metric_value, needs_actions=True),
    "critic": AdaptationLoss(init=critic_init, value=critic_value, needs_actions=True),
    "critic-linear": AdaptationLoss(init=with_linear_base(critic_init), value=critic_value, needs_actions=True),
    "linear": AdaptationLoss(init=linear_init, value=linear_value, needs_actions=False),
}
