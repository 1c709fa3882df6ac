"""The learned imitation procedure: K inner SGD steps with per-parameter learned rates.

``theta_{k+1} = theta_k - alpha_k * clip(grad_theta L_phi(theta_k, demo_{k mod n_demos}))``.
The inner gradient stays in the graph, so the meta-gradient is second order unless
``first_order`` drops it (ablation).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp

from leafjax.types import Demos, MetaParams, moving_frames

INNER_LR = 0.05  # the value every per-parameter inner learning rate alpha starts at
INNER_GRAD_CLIP = 1.0  # global-norm clip of each inner gradient

if TYPE_CHECKING:
    from leafjax.losses import AdaptationLoss


def init_alpha(theta, inner_steps: int, value: float):
    """One learning rate per parameter and per inner step, all starting at ``value``."""
    return jax.tree.map(lambda p: jnp.full((inner_steps, *p.shape), value, p.dtype), theta)


def clip_by_global_norm(tree, max_norm: float):
    """``tree`` scaled so its global L2 norm is at most ``max_norm`` (differentiable at 0)."""
    sq = sum(jnp.sum(x**2) for x in jax.tree.leaves(tree))
    norm = jnp.sqrt(sq + 1e-12)
    scale = jnp.minimum(1.0, max_norm / norm)
    return jax.tree.map(lambda x: x * scale, tree)


def make_adapt(policy_mean: Callable, loss: AdaptationLoss, grad_clip: float, first_order: bool,
               min_action: float = 0.0):
    """Returns ``adapt(meta, demos [K, T, ...], steps) -> theta'`` (``steps`` static); the inner
    loss sees only the demo frames whose action norm exceeds ``min_action`` (0: every frame)."""

    def inner_loss(theta, phi, demo: Demos) -> jax.Array:
        return loss.value(phi, demo, policy_mean(theta, demo.obs))

    def adapt(meta: MetaParams, demos: Demos, steps: int):
        n_alpha = jax.tree.leaves(meta.alpha)[0].shape[0]
        if steps > n_alpha:
            raise ValueError(f"{steps} inner steps asked for, but alpha was meta-learned for {n_alpha}")
        demos = moving_frames(demos, min_action)
        n_demos = demos.mask.shape[0]

        def step(theta, xs):
            alpha_k, k = xs
            demo = jax.tree.map(lambda x: x[k % n_demos], demos)
            grad = clip_by_global_norm(jax.grad(inner_loss)(theta, meta.phi, demo), grad_clip)
            if first_order:
                grad = jax.lax.stop_gradient(grad)
            return jax.tree.map(lambda p, a, g: p - a * g, theta, alpha_k, grad), None

        alpha = jax.tree.map(lambda a: a[:steps], meta.alpha)
        # Unrolled: a few steps, and a rolled loop (forward and its second-order backward) costs a
        # while loop per pass; unrolled, the meta-updates took 15% less on the 2-core CPU (bench/RESULTS.md).
        theta, _ = jax.lax.scan(step, meta.theta, (alpha, jnp.arange(steps)), unroll=True)
        return theta

    return adapt
