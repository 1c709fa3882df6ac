"""LeaF's meta-train step: sample tasks, adapt, roll out, GAE, then ``n_meta`` PPO updates that each re-adapt.

``make_train_step(cfg, family)`` returns one pure ``train_step(state, key, data) -> (state, metrics)``
built from ``vmap`` (over tasks) and ``lax.scan`` (over time and over meta-updates), as purejaxrl's
``make_train``; ``data`` is the training :class:`DemoSet`, an argument rather than a constant, so
``jax.vmap(train_step, (0, 0, None))`` runs several seeds on the same demos.  The step's skeleton,
:func:`make_outer_step`, takes the outer objective as an argument: meta-imitation's module passes
its own.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import optax

from leafjax import health, networks, ppo
from leafjax.config import Config
from leafjax.meta import Learner
from leafjax.rollout import rollout_groups
from leafjax.types import Demos, DemoSet, MetaBatch, MetaParams, TrainState, Trajectory
from tasks.base import TaskFamily

ALPHA_STATS = ("alpha_mean", "alpha_abs_max", "alpha_min", "alpha_max")


def keep(tree):
    """The identity: per-task arrays stay where jit puts them (no sharding constraint)."""
    return tree


def sample_tasks(cfg: Config, train_set: DemoSet, key: jax.Array):
    """``tasks_per_batch`` distinct training tasks: (tasks, demos, perfect demos), leading axis B."""
    idx = jax.random.choice(key, train_set.n_tasks, (cfg.tasks_per_batch,), replace=False)
    return jax.tree.map(lambda x: x[idx], (train_set.task, train_set.demos, train_set.perfect))


def adapt_tasks(learner: Learner, params: MetaParams, demos: Demos):
    """theta' of every task: policy parameters with a leading axis B."""
    return jax.vmap(learner.adapt, (None, 0, None))(params, demos, learner.cfg.inner_steps)


def rollout_tasks(learner: Learner, thetas, theta, tasks, key: jax.Array, envs: int):
    """``envs`` episodes of each task's adapted policy ``[B, T, envs, ...]`` and one of the unadapted
    ``theta`` ``[B, T, 1, ...]`` (pre-adaptation success, for the logs), stepped in one scan
    (:func:`rollout_groups`)."""
    roll = lambda th, task, k: tuple(rollout_groups(learner.family, learner.policy_mean, (th, theta), task, k,
                                                    (envs, 1)))
    return jax.vmap(roll)(thetas, tasks, jax.random.split(key, learner.cfg.tasks_per_batch))


def advantages(traj: Trajectory) -> jax.Array:
    """One task's GAE against a closed-form linear baseline, normalised: ``[T, E]``."""
    returns = ppo.discounted_returns(traj.rewards, ppo.GAMMA)
    values = ppo.linear_baseline(traj.obs, returns, ppo.BASELINE_REG)
    adv, _ = ppo.gae(traj.rewards, values, ppo.GAMMA, ppo.GAE_LAMBDA)
    return ppo.normalise(adv)


def meta_batch(demos: Demos, perfect: Demos, traj: Trajectory) -> MetaBatch:
    """The rollouts ``[B, T, E, ...]`` with their per-task GAE advantages, ready for the meta-updates."""
    return MetaBatch(demos=demos, obs=traj.obs, actions=traj.actions, logp_old=traj.logp,
                     advantages=jax.vmap(advantages)(traj), perfect=perfect)


def ppo_loss(learner: Learner, params: MetaParams, batch: MetaBatch):
    """LeaF's outer objective: PPO's clipped surrogate of the re-adapted policies minus an entropy
    bonus, averaged over the B tasks; (scalar, aux of scalars)."""
    cfg = learner.cfg

    def per_task(demos, obs, actions, logp_old, adv):
        theta = learner.adapt(params, demos, cfg.inner_steps)
        logp = networks.gaussian_log_prob(learner.policy_mean(theta, obs), networks.log_std(theta), actions)
        surrogate = ppo.clipped_surrogate(logp, logp_old, adv, ppo.CLIP)
        ratio = jnp.exp(logp - logp_old)
        return (
            surrogate,
            networks.gaussian_entropy(networks.log_std(theta)),
            jnp.mean(logp_old - logp),
            jnp.mean(jnp.abs(ratio - 1.0) > ppo.CLIP),
        )

    surrogate, entropy, kl, clip_frac = jax.vmap(per_task)(
        batch.demos, batch.obs, batch.actions, batch.logp_old, batch.advantages
    )
    loss = surrogate.mean() - cfg.entropy_coef * entropy.mean()
    return loss, {"surrogate": surrogate.mean(), "entropy": entropy.mean(), "approx_kl": kl.mean(),
                  "clip_frac": clip_frac.mean()}


def meta_updates(learner: Learner, outer_loss, params: MetaParams, opt_state, batch: MetaBatch):
    """``n_meta`` AdamW steps on ``outer_loss(learner, params, batch) -> (loss, aux)`` (each re-adapts):
    ((params, opt_state), per-step (loss, aux, grad_norm) with a leading axis n_meta).  The rate is
    the optimiser's schedule of its update count (:func:`leafjax.meta.meta_lr_schedule`)."""
    loss_fn = lambda p, b: outer_loss(learner, p, b)

    def update(carry, _):
        params, opt_state = carry
        (loss, aux), grads = jax.value_and_grad(loss_fn, has_aux=True)(params, batch)
        updates, opt_state = learner.optimizer.update(grads, opt_state, params)
        return (optax.apply_updates(params, updates), opt_state), (loss, aux, optax.tree.norm(grads))

    return jax.lax.scan(update, (params, opt_state), None, length=learner.cfg.n_meta)


def alpha_stats(alpha) -> dict:
    """Mean, largest |alpha|, min and max over every inner rate; zeros without inner steps (plain PPO)."""
    alphas = jnp.concatenate([jnp.zeros((0,))] + [a.ravel() for a in jax.tree.leaves(alpha)])
    if alphas.size == 0:
        return dict.fromkeys(ALPHA_STATS, jnp.zeros(()))
    return dict(zip(ALPHA_STATS, (alphas.mean(), jnp.abs(alphas).max(), alphas.min(), alphas.max())))


def step_metrics(traj: Trajectory, pre: Trajectory, params: MetaParams, loss, aux, grad_norm) -> dict:
    """One iteration's scalars from its rollouts ``[B, T, E, ...]`` and its updates' ``[n_meta]`` outputs."""
    return {
        "train_success": traj.success.mean(),
        "pre_success": pre.success.mean(),
        "train_return": traj.rewards.sum(1).mean(),
        "loss_first": loss[0],
        "loss_last": loss[-1],
        "approx_kl": aux["approx_kl"][-1],
        "clip_frac": aux["clip_frac"][-1],
        "entropy": aux["entropy"][-1],
        "grad_norm": grad_norm.mean(),
        **alpha_stats(params.alpha),
        "nonfinite": health.nonfinite_flags(loss, grad_norm, params.theta, params.alpha, params.phi),
    }


def make_outer_step(learner: Learner, outer_loss, envs: int, shard=keep):
    """``train_step(state, key, data) -> (state, metrics)`` of a method that adapts per task, rolls the
    adapted policies out (``envs`` episodes each) and takes ``n_meta`` steps on ``outer_loss``.

    ``shard(tree)`` places per-task arrays (leading axis B), e.g. a sharding constraint along the
    task axis (:mod:`leafjax.sharding`)."""
    cfg = learner.cfg

    def train_step(state: TrainState, key: jax.Array, data: DemoSet):
        if cfg.tasks_per_batch > data.n_tasks:
            raise ValueError(f"tasks_per_batch={cfg.tasks_per_batch} exceeds the {data.n_tasks} training tasks")
        key_tasks, key_roll = jax.random.split(key)
        tasks, demos, perfect = shard(sample_tasks(cfg, data, key_tasks))
        thetas = adapt_tasks(learner, state.params, demos)
        traj, pre = shard(rollout_tasks(learner, thetas, state.params.theta, tasks, key_roll, envs))
        batch = shard(meta_batch(demos, perfect, traj))
        (params, opt_state), (loss, aux, grad_norm) = meta_updates(learner, outer_loss, state.params,
                                                                   state.opt_state, batch)
        metrics = step_metrics(traj, pre, params, loss, aux, grad_norm)
        return state.replace(params=params, opt_state=opt_state, step=state.step + 1), metrics

    return train_step


def make_train_step(cfg: Config, family: TaskFamily, shard=keep):
    """LeaF's ``train_step(state, key, data)``: PPO on ``envs_per_task`` episodes of each adapted policy."""
    return make_outer_step(Learner(cfg, family), ppo_loss, cfg.envs_per_task, shard)


def adapt(learner: Learner, params: MetaParams, demos: Demos, inner_steps: int, key: jax.Array):
    """The policy of one task: ``inner_steps`` meta-learned steps from theta on its demos ``[K, T, ...]``
    (``key`` unused: the adaptation is deterministic)."""
    return learner.adapt(params, demos, inner_steps)


def describe(cfg: Config, inner_steps: int) -> str:
    """The evaluation's account of this adaptation."""
    return f"{inner_steps} meta-learned SGD steps on the task's demos"
