"""The meta-train step: adapt, roll out, GAE, then ``n_meta`` PPO steps that each re-adapt.

``make_train_step(cfg, family, train_set)`` returns one pure ``train_step(state, key)`` built
from ``vmap`` (over tasks) and ``lax.scan`` (over time and over meta-updates).  It closes over
the training demos only, so ``jax.vmap(train_step)`` over a seed axis of states runs several
seeds at once.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import optax

from leafjax import health, networks, ppo
from leafjax.adapt import init_alpha, make_adapt
from leafjax.config import Config
from leafjax.errors import ConfigError
from leafjax.losses import LOSSES, l2_value
from leafjax.methods import Method, get_method
from leafjax.rollout import rollout_groups
from leafjax.types import Demos, DemoSet, MetaBatch, MetaParams, TrainState, Trajectory
from tasks.base import TaskFamily
from tasks.registry import check_name, make

POLICIES = ("mlp", "slots")


def policy_layout(cfg: Config, family: TaskFamily):
    """The family's SlotLayout for ``--policy slots``; None for the MLP policy."""
    check_name("policy", cfg.policy, POLICIES)
    if cfg.policy == "mlp":
        return None
    if family.slot_layout is None:
        raise ConfigError(f"--policy slots: the {family.name} family's observation lists no target slots; use --policy mlp")
    return family.slot_layout


# A learned loss with a linear base: DAML's linear loss plus the learned part, so that it starts as
# meta-imitation's (a warm-started run takes that stage's linear loss as its base, leafjax.start).
LINEAR_BASED = {"critic": "critic-linear", "metric": "metric-linear"}


def loss_name(method: Method, cfg: Config) -> str:
    """The adaptation loss of ``method`` under ``cfg`` (a key of LOSSES): leaf-critic's and leaf-metric's
    on a linear base when the run is warm-started (``cfg.warm_start``)."""
    loss = method.loss or "l2"
    return LINEAR_BASED[loss] if cfg.warm_start and loss in LINEAR_BASED else loss


def family_of(cfg: Config) -> TaskFamily:
    """The task family ``cfg`` trains and evaluates on, with its own default config (reward, thresholds)."""
    return make(cfg.data.family)


class Learner:
    """The pure functions of one config, built once: policy, adaptation, losses, optimiser."""

    def __init__(self, cfg: Config, family: TaskFamily):
        self.cfg = cfg
        self.family = family
        self.method = get_method(cfg.method)
        self.loss = LOSSES[loss_name(self.method, cfg)]
        self.layout = policy_layout(cfg, family)
        self.policy_mean = networks.make_policy(family.action_size, cfg.hidden, cfg.mean_init_scale, self.layout)
        self.adapt = make_adapt(self.policy_mean, self.loss, cfg.inner_grad_clip, cfg.first_order,
                                cfg.inner_min_action)
        self.optimizer = make_optimizer(cfg)

    def init_params(self, key: jax.Array) -> MetaParams:
        cfg, fam = self.cfg, self.family
        key_theta, key_phi = jax.random.split(key)
        theta = networks.init_policy(
            key_theta, fam.observation_size, fam.action_size, cfg.hidden, cfg.mean_init_scale, cfg.init_log_std,
            self.layout,
        )
        phi = self.loss.init(key_phi, fam.observation_size, fam.action_size, cfg.loss_hidden)
        return MetaParams(theta=theta, alpha=init_alpha(theta, cfg.inner_steps, cfg.inner_lr), phi=phi)

    def init_state(self, seed: int) -> TrainState:
        key = jax.random.PRNGKey(seed)
        key_init, key_run = jax.random.split(key)
        params = self.init_params(key_init)
        return TrainState(
            params=params, opt_state=self.optimizer.init(params), key=key_run, step=jnp.zeros((), jnp.int32)
        )

    def outer_loss(self, params: MetaParams, batch: MetaBatch):
        """The method's meta-objective: PPO for LeaF, behaviour cloning for meta-imitation."""
        if self.method.kind == "meta-imitation":
            return self.imitation_loss(params, batch)
        return self.ppo_loss(params, batch)

    def imitation_loss(self, params: MetaParams, batch: MetaBatch):
        """DAML's outer objective: L2 behaviour cloning of theta' on a held-out perfect demo."""

        def per_task(demos, perfect):
            theta = self.adapt(params, demos, self.cfg.inner_steps)
            return l2_value({}, perfect, self.policy_mean(theta, perfect.obs))

        loss = jax.vmap(per_task)(batch.demos, batch.perfect).mean()
        zero = jnp.zeros(())
        return loss, {"surrogate": loss, "entropy": zero, "approx_kl": zero, "clip_frac": zero}

    def ppo_loss(self, params: MetaParams, batch: MetaBatch):
        """PPO clipped surrogate of the re-adapted policies minus an entropy bonus; scalar + aux."""
        cfg = self.cfg

        def per_task(demos, obs, actions, logp_old, adv):
            theta = self.adapt(params, demos, cfg.inner_steps)
            logp = networks.gaussian_log_prob(self.policy_mean(theta, obs), networks.log_std(theta), actions)
            surrogate = ppo.clipped_surrogate(logp, logp_old, adv, cfg.ppo_clip)
            ratio = jnp.exp(logp - logp_old)
            return (
                surrogate,
                networks.gaussian_entropy(networks.log_std(theta)),
                jnp.mean(logp_old - logp),
                jnp.mean(jnp.abs(ratio - 1.0) > cfg.ppo_clip),
            )

        surrogate, entropy, kl, clip_frac = jax.vmap(per_task)(
            batch.demos, batch.obs, batch.actions, batch.logp_old, batch.advantages
        )
        loss = surrogate.mean() - cfg.entropy_coef * entropy.mean()
        return loss, {"surrogate": surrogate.mean(), "entropy": entropy.mean(), "approx_kl": kl.mean(),
                      "clip_frac": clip_frac.mean()}

    def advantages(self, traj: Trajectory) -> jax.Array:
        """Per-task GAE against a closed-form linear baseline, normalised: ``[T, E]``."""
        cfg = self.cfg
        returns = ppo.discounted_returns(traj.rewards, cfg.gamma)
        values = ppo.linear_baseline(traj.obs, returns, cfg.baseline_reg)
        adv, _ = ppo.gae(traj.rewards, values, cfg.gamma, cfg.gae_lambda)
        return ppo.normalise(adv)

    def sample_tasks(self, train_set: DemoSet, key: jax.Array):
        """``tasks_per_batch`` distinct training tasks: (tasks, demos, perfect demos), leading axis B."""
        idx = jax.random.choice(key, train_set.n_tasks, (self.cfg.tasks_per_batch,), replace=False)
        return jax.tree.map(lambda x: x[idx], (train_set.task, train_set.demos, train_set.perfect))

    def adapt_tasks(self, params: MetaParams, demos: Demos):
        """theta' of every task: policy parameters with a leading axis B."""
        return jax.vmap(self.adapt, (None, 0, None))(params, demos, self.cfg.inner_steps)

    @property
    def rollout_envs(self) -> int:
        """Episodes of each task's adapted policy per iteration: ``envs_per_task``, but one for
        meta-imitation, whose outer objective (cloning a perfect demo) uses no rollout: its episodes
        only feed the success log, so more would cost time and change nothing it learns."""
        return 1 if self.method.kind == "meta-imitation" else self.cfg.envs_per_task

    def rollout_tasks(self, thetas, theta, tasks, key: jax.Array):
        """``rollout_envs`` episodes of each task's adapted policy ``[B, T, E, ...]`` and one of the
        unadapted ``theta`` ``[B, T, 1, ...]`` (pre-adaptation success, for the logs), stepped in one
        scan (:func:`rollout_groups`)."""
        cfg = self.cfg
        roll = lambda th, task, k: tuple(rollout_groups(self.family, self.policy_mean, (th, theta), task, k,
                                                        (self.rollout_envs, 1)))
        return jax.vmap(roll)(thetas, tasks, jax.random.split(key, cfg.tasks_per_batch))

    def meta_batch(self, demos: Demos, perfect: Demos, traj: Trajectory) -> MetaBatch:
        """The rollouts with their per-task GAE advantages, ready for the meta-updates."""
        return MetaBatch(demos=demos, obs=traj.obs, actions=traj.actions, logp_old=traj.logp,
                         advantages=jax.vmap(self.advantages)(traj), perfect=perfect)

    def meta_updates(self, params: MetaParams, opt_state, batch: MetaBatch):
        """``n_meta`` AdamW steps on the outer loss (each re-adapts): ((params, opt_state), per-step
        (loss, aux, grad_norm) with a leading axis n_meta)."""

        def update(carry, _):
            params, opt_state = carry
            (loss, aux), grads = jax.value_and_grad(self.outer_loss, has_aux=True)(params, batch)
            updates, opt_state = self.optimizer.update(grads, opt_state, params)
            return (optax.apply_updates(params, updates), opt_state), (loss, aux, optax.tree.norm(grads))

        return jax.lax.scan(update, (params, opt_state), None, length=self.cfg.n_meta)

    def make_train_step(self, train_set: DemoSet, shard=lambda tree: tree):
        """``train_step(state, key) -> (state, metrics)``, closing over the training demos.

        ``shard(tree)`` places per-task arrays (leading axis B), e.g. a sharding constraint
        along the task axis (:mod:`leafjax.sharding`); by default they stay where jit puts them.
        """
        cfg = self.cfg
        if cfg.tasks_per_batch > train_set.n_tasks:
            raise ValueError(f"tasks_per_batch={cfg.tasks_per_batch} exceeds the {train_set.n_tasks} training tasks")

        def train_step(state: TrainState, key: jax.Array):
            key_tasks, key_roll = jax.random.split(key)
            tasks, demos, perfect = shard(self.sample_tasks(train_set, key_tasks))
            traj, pre = shard(self.rollout_tasks(self.adapt_tasks(state.params, demos), state.params.theta, tasks,
                                                 key_roll))
            batch = shard(self.meta_batch(demos, perfect, traj))
            (params, opt_state), (loss, aux, grad_norm) = self.meta_updates(state.params, state.opt_state, batch)
            metrics = {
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
            new_state = state.replace(params=params, opt_state=opt_state, step=state.step + 1)
            return new_state, metrics

        return train_step

    def bc_loss(self, theta, demos: Demos) -> jax.Array:
        """Masked L2 behaviour cloning over demo steps flattened to ``[S, ...]``."""
        return l2_value({}, demos, self.policy_mean(theta, demos.obs))

    def make_bc_many(self, train_set: DemoSet):
        """``fit(state) -> state``: BC from scratch on minibatches of every training demo step."""
        cfg = self.cfg
        flat = jax.tree.map(lambda x: x.reshape(-1, *x.shape[3:]), train_set.demos)
        valid = jnp.nonzero(flat.mask)[0]
        opt = optax.adam(cfg.bc_lr)

        def fit(state: TrainState) -> TrainState:
            theta = state.params.theta

            def step(carry, key):
                th, opt_state = carry
                rows = valid[jax.random.randint(key, (cfg.bc_batch,), 0, valid.shape[0])]
                batch = jax.tree.map(lambda x: x[rows], flat)
                grads = jax.grad(self.bc_loss)(th, batch)
                updates, opt_state = opt.update(grads, opt_state, th)
                return (optax.apply_updates(th, updates), opt_state), None

            keys = jax.random.split(state.key, cfg.bc_many_steps)
            (theta, _), _ = jax.lax.scan(step, (theta, opt.init(theta)), keys)
            return state.replace(params=state.params.replace(theta=theta), step=jnp.asarray(1, jnp.int32))

        return fit


ALPHA_STATS = ("alpha_mean", "alpha_abs_max", "alpha_min", "alpha_max")


def make_optimizer(cfg: Config) -> optax.GradientTransformation:
    """The meta-optimiser: the meta-gradient clipped to global norm ``meta_grad_clip``, then AdamW at
    :func:`meta_lr_schedule`'s rate."""
    return optax.chain(
        optax.clip_by_global_norm(cfg.meta_grad_clip),
        optax.adamw(meta_lr_schedule(cfg), weight_decay=cfg.weight_decay),
    )


def meta_lr_schedule(cfg: Config):
    """The meta learning rate at each of the run's ``iterations * n_meta`` updates (an optax schedule
    of the update count): ``meta_lr``, cosine-decayed to ``meta_lr_final`` of it at the last update,
    times each factor of ``meta_lr_scales`` from its iteration on.  A constant rate stays a float (a
    schedule adds its step count to the optimiser state, which would change a checkpoint's layout)."""
    if not 0.0 <= cfg.meta_lr_final <= 1.0:
        raise ConfigError(f"--meta-lr-final {cfg.meta_lr_final}: must be in [0, 1] (a fraction of --meta-lr)")
    iterations = [it for it, _ in cfg.meta_lr_scales]
    if any(not 0.0 < f <= 1.0 for _, f in cfg.meta_lr_scales) or any(it <= 0 for it in iterations) \
            or iterations != sorted(set(iterations)):
        raise ConfigError(f"--meta-lr-scales {cfg.meta_lr_scales}: (iteration, factor) pairs, iterations increasing "
                          "from 1, factors in (0, 1]")
    if cfg.meta_lr_final == 1.0 and not cfg.meta_lr_scales:
        return cfg.meta_lr
    base = (optax.constant_schedule(cfg.meta_lr) if cfg.meta_lr_final == 1.0
            else optax.cosine_decay_schedule(cfg.meta_lr, cfg.iterations * cfg.n_meta, alpha=cfg.meta_lr_final))
    if not cfg.meta_lr_scales:
        return base
    steps = optax.piecewise_constant_schedule(1.0, {it * cfg.n_meta: f for it, f in cfg.meta_lr_scales})
    return lambda count: base(count) * steps(count)


def alpha_stats(alpha) -> dict:
    """Mean, largest |alpha|, min and max over every inner rate; zeros without inner steps (plain PPO)."""
    alphas = jnp.concatenate([jnp.zeros((0,))] + [a.ravel() for a in jax.tree.leaves(alpha)])
    if alphas.size == 0:
        return dict.fromkeys(ALPHA_STATS, jnp.zeros(()))
    return dict(zip(ALPHA_STATS, (alphas.mean(), jnp.abs(alphas).max(), alphas.min(), alphas.max())))


def select_region(demo_set: DemoSet, region: str) -> DemoSet:
    """The tasks of ``region``: "all", or "left" (goal x < 0, the masked meta-imitation row)."""
    if region == "all":
        return demo_set
    keep = np.asarray(jax.vmap(lambda task: task.goal)(demo_set.task))[:, 0] < 0
    return jax.tree.map(lambda x: x[keep], demo_set)
