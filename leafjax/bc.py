"""Behaviour cloning from scratch, the baselines: one Adam fitting loop, :func:`fit`, for both.

bc-few fits a fresh policy to each evaluated task's own demos (full batch, ``bc_steps`` steps);
bc-many fits one policy before evaluation to minibatches of every training demo step
(``BC_MANY_STEPS`` steps of ``BC_BATCH`` steps each) and evaluates it unadapted.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import optax

from leafjax.config import Config
from leafjax.losses import l2_value
from leafjax.meta import Learner
from leafjax.types import Demos, DemoSet, MetaParams, TrainState

BC_LR = 3e-3  # Adam's learning rate of both baselines
BC_MANY_STEPS = 3000  # bc-many: Adam steps on minibatches of every training demo
BC_BATCH = 2048  # bc-many: demo steps per minibatch


def cloning_loss(policy_mean, theta, demos: Demos) -> jax.Array:
    """Masked L2 behaviour cloning of ``policy_mean(theta, .)`` on demo steps with any leading axes."""
    return l2_value({}, demos, policy_mean(theta, demos.obs))


def fit(policy_mean, lr: float, theta, batch_of, steps: int, keys=None):
    """``theta`` after ``steps`` Adam steps on :func:`cloning_loss`; step ``i`` fits ``batch_of(keys[i])``
    (``batch_of(None)`` without keys: a fixed batch)."""
    opt = optax.adam(lr)

    def step(carry, key):
        th, opt_state = carry
        grads = jax.grad(lambda t: cloning_loss(policy_mean, t, batch_of(key)))(th)
        updates, opt_state = opt.update(grads, opt_state, th)
        return (optax.apply_updates(th, updates), opt_state), None

    (theta, _), _ = jax.lax.scan(step, (theta, opt.init(theta)), keys, length=steps)
    return theta


def flat_steps(demos: Demos, lead: int) -> Demos:
    """``demos`` with their ``lead`` leading axes (tasks, demos, steps) flattened into one, ``[S, ...]``."""
    return jax.tree.map(lambda x: x.reshape(-1, *x.shape[lead:]), demos)


def adapt_few(learner: Learner, params: MetaParams | None, demos: Demos, inner_steps: int, key: jax.Array):
    """bc-few's policy of one task: a fresh init from ``key`` fitted to its demos ``[K, T, ...]``
    (``bc_steps`` steps; none when ``inner_steps`` is 0)."""
    cfg = learner.cfg
    flat = flat_steps(demos, 2)
    return fit(learner.policy_mean, BC_LR, learner.init_params(key).theta, lambda _: flat,
               cfg.bc_steps if inner_steps else 0)


def adapt_many(learner: Learner, params: MetaParams, demos: Demos, inner_steps: int, key: jax.Array):
    """bc-many's policy of any task: the one fitted before evaluation, unadapted."""
    return params.theta


def make_fit(learner: Learner, train_set: DemoSet):
    """bc-many's ``fit(state) -> state``: theta fitted to minibatches of every training demo step (the
    demos ``[N, K, T, ...]`` are closed over: which steps are valid is found once, outside jit)."""
    flat = flat_steps(train_set.demos, 3)
    valid = jnp.nonzero(flat.mask)[0]

    def minibatch(key):
        rows = valid[jax.random.randint(key, (BC_BATCH,), 0, valid.shape[0])]
        return jax.tree.map(lambda x: x[rows], flat)

    def fit_state(state: TrainState) -> TrainState:
        keys = jax.random.split(state.key, BC_MANY_STEPS)
        theta = fit(learner.policy_mean, BC_LR, state.params.theta, minibatch, BC_MANY_STEPS, keys)
        return state.replace(params=state.params.replace(theta=theta), step=jnp.asarray(1, jnp.int32))

    return fit_state


def describe_few(cfg: Config, inner_steps: int) -> str:
    return f"{cfg.bc_steps if inner_steps else 0} Adam steps of BC from scratch on the task's demos"


def describe_many(cfg: Config, inner_steps: int) -> str:
    return "none: one BC policy for every task"
