"""Meta-imitation (DAML-style): LeaF's step with behaviour cloning of a held-out perfect demo outside.

The inner loop is LeaF's (a learned loss on the task's demos); the outer objective clones each
task's perfect demo with the adapted policy, so it needs no rollout: the step rolls out one episode
per task, which only feeds the success log (more would cost time and change nothing it learns).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from leafjax import leaf
from leafjax.bc import cloning_loss
from leafjax.config import Config
from leafjax.meta import Learner
from leafjax.types import MetaBatch, MetaParams
from tasks.base import TaskFamily

ROLLOUT_ENVS = 1  # episodes per task and iteration: for the logs only


def imitation_loss(learner: Learner, params: MetaParams, batch: MetaBatch):
    """L2 cloning of each task's perfect demo ``[B, T, ...]`` by its adapted policy, averaged over the
    B tasks; (scalar, aux with PPO's keys, the PPO-only ones 0)."""

    def per_task(demos, perfect):
        theta = learner.adapt(params, demos, learner.cfg.inner_steps)
        return cloning_loss(learner.policy_mean, theta, perfect)

    loss = jax.vmap(per_task)(batch.demos, batch.perfect).mean()
    zero = jnp.zeros(())
    return loss, {"surrogate": loss, "entropy": zero, "approx_kl": zero, "clip_frac": zero}


def make_train_step(cfg: Config, family: TaskFamily, shard=leaf.keep):
    """Meta-imitation's ``train_step(state, key, data)``: LeaF's, with :func:`imitation_loss` outside."""
    return leaf.make_outer_step(Learner(cfg, family), imitation_loss, ROLLOUT_ENVS, shard)
