"""Held-out evaluation: adapt on each task's demos, roll the adapted policy out, count successes.

Episodes use the policy's mean action (the deterministic policy); episode ``e`` is of task
``e mod N`` with its own start state, so any number of episodes can be drawn from a fold.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import optax

from leafjax import networks
from leafjax.demos import Demos, DemoSet
from leafjax.losses import l2_value
from leafjax.meta import Learner
from leafjax.rollout import rollout


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (95% for z = 1.96)."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def behaviour_cloning(learner: Learner, demos: Demos, key: jax.Array, steps: int):
    """A policy trained from scratch on ``demos`` [K, T, ...] with Adam on the masked L2 loss."""
    cfg = learner.cfg
    theta = learner.init_params(key).theta
    flat = Demos(
        obs=demos.obs.reshape(-1, demos.obs.shape[-1]),
        actions=demos.actions.reshape(-1, demos.actions.shape[-1]),
        mask=demos.mask.reshape(-1),
    )
    opt = optax.adam(cfg.bc_lr)
    loss = lambda th: l2_value({}, flat, learner.policy_mean(th, flat.obs))

    def step(carry, _):
        th, state = carry
        grads = jax.grad(loss)(th)
        updates, state = opt.update(grads, state, th)
        return (optax.apply_updates(th, updates), state), None

    (theta, _), _ = jax.lax.scan(step, (theta, opt.init(theta)), None, length=steps)
    return theta


def adapted_theta(learner: Learner, params, demos: Demos, inner_steps: int, key: jax.Array):
    """The policy a method produces from one task's demos."""
    if learner.method.kind == "bc":
        return behaviour_cloning(learner, demos, key, learner.cfg.bc_steps if inner_steps else 0)
    return learner.adapt(params, demos, inner_steps)


def episode_successes(learner: Learner, params, demo_set: DemoSet, episodes: int, inner_steps: int, key):
    """Success ``[episodes]`` of the adapted, deterministic policy; episode e is task e mod N."""
    fam = learner.family
    idx = jnp.arange(episodes) % demo_set.n_tasks

    def one(i, k):
        key_adapt, key_roll = jax.random.split(k)
        demos = jax.tree.map(lambda x: x[i], demo_set.demos)
        task = jax.tree.map(lambda x: x[i], demo_set.task)
        theta = adapted_theta(learner, params, demos, inner_steps, key_adapt)
        return rollout(fam, learner.policy_mean, theta, task, key_roll, 1, deterministic=True).success[0]

    return jax.jit(jax.vmap(one))(idx, jax.random.split(key, episodes))


def summarise(successes) -> dict:
    n = int(successes.shape[0])
    k = int(successes.sum())
    lo, hi = wilson_interval(k, n)
    return {"episodes": n, "successes": k, "success_rate": k / n, "ci95": [round(lo, 4), round(hi, 4)]}
