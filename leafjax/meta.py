"""What every method of one config shares: its family, policy, adaptation loss and meta-optimiser.

:class:`Learner` holds them built (the pure functions the algorithms call); the algorithms
themselves are :mod:`leafjax.leaf`, :mod:`leafjax.meta_imitation` and :mod:`leafjax.bc`, looked up
by a method's kind in :mod:`leafjax.algorithms`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import optax

from leafjax import networks
from leafjax.adapt import init_alpha, make_adapt
from leafjax.config import Config
from leafjax.errors import ConfigError
from leafjax.losses import LOSSES
from leafjax.methods import Method, get_method
from leafjax.types import DemoSet, MetaParams, TrainState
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


# (method's loss, base) -> the loss with that base, for the learned losses whose fixed part can be chosen
BASED_LOSSES = {
    ("critic", "l2"): "critic",
    ("critic", "linear"): "critic-linear",
    ("metric", "l2"): "metric",
    ("metric", "linear"): "metric-linear",
}
CRITIC_BASES = sorted({base for _, base in BASED_LOSSES})


def loss_name(method: Method, cfg: Config) -> str:
    """The adaptation loss of ``method`` under ``cfg`` (a key of LOSSES): leaf-critic's and leaf-metric's
    by their base (``cfg.critic_base``)."""
    check_name("critic base", cfg.critic_base, CRITIC_BASES)
    loss = method.loss or "l2"
    if (loss, cfg.critic_base) in BASED_LOSSES:
        return BASED_LOSSES[loss, cfg.critic_base]
    if cfg.critic_base != "l2":
        raise ConfigError(f"--critic-base {cfg.critic_base}: only leaf-critic and leaf-metric have a base to choose "
                       f"(method {method.name})")
    return loss


def family_of(cfg: Config) -> TaskFamily:
    """The task family ``cfg`` trains and evaluates on, with its reward's options."""
    family = make(cfg.data.family)
    if cfg.door_progress_cap == 1.0:
        return family
    if not getattr(family, "n_doors", 0):
        raise ConfigError(f"--door-progress-cap {cfg.door_progress_cap}: the {cfg.data.family} family has no doors")
    if not cfg.door_progress_cap > 0:
        raise ConfigError(f"--door-progress-cap {cfg.door_progress_cap}: must be > 0")
    return make(cfg.data.family, door_progress_cap=cfg.door_progress_cap)


class Learner:
    """The pieces of one config, built once and shared by every algorithm: the policy, its
    adaptation (loss and inner loop), the meta-optimiser, and a fresh state."""

    def __init__(self, cfg: Config, family: TaskFamily):
        self.cfg = cfg
        self.family = family
        self.method = get_method(cfg.method)
        self.loss = LOSSES[loss_name(self.method, cfg)]
        self.layout = policy_layout(cfg, family)
        self.policy_mean = networks.make_policy(family.action_size, cfg.hidden, cfg.mean_init_scale, cfg.mask_obs,
                                                self.layout)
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


def make_optimizer(cfg: Config):
    """The meta-optimiser: AdamW on the clipped meta-gradient."""
    return optax.chain(
        optax.clip_by_global_norm(cfg.meta_grad_clip),
        optax.adamw(meta_lr_schedule(cfg), weight_decay=cfg.weight_decay),
    )


def meta_lr_schedule(cfg: Config):
    """The meta learning rate: constant, or cosine-decayed to ``meta_lr_final * meta_lr`` at the
    last of the run's ``iterations * n_meta`` updates (a schedule adds its step count to the
    optimiser state, so a constant rate stays a float and older checkpoints keep their layout)."""
    if not 0.0 <= cfg.meta_lr_final <= 1.0:
        raise ConfigError(f"--meta-lr-final {cfg.meta_lr_final}: must be in [0, 1] (a fraction of --meta-lr)")
    if not 0.0 < cfg.meta_lr_drop <= 1.0:
        raise ConfigError(f"--meta-lr-drop {cfg.meta_lr_drop}: must be in (0, 1] (a fraction of the rate)")
    if cfg.meta_lr_final == 1.0:
        return cfg.meta_lr
    return optax.cosine_decay_schedule(cfg.meta_lr, cfg.iterations * cfg.n_meta, alpha=cfg.meta_lr_final)


def meta_lr_factor(cfg: Config, iteration):
    """The meta learning rate's step-down at ``iteration`` (0-based, a traced int): ``meta_lr_drop``
    from ``meta_lr_drop_at`` on, else 1; None when the config has no step-down.  It scales AdamW's
    whole update, weight decay included, as a lower rate would, and leaves the optimiser state's
    layout alone, so a run can be resumed with it from a checkpoint written without it."""
    if cfg.meta_lr_drop_at <= 0 or cfg.meta_lr_drop == 1.0:
        return None
    return jnp.where(iteration >= cfg.meta_lr_drop_at, cfg.meta_lr_drop, 1.0)


def keep_if(keep, old, new):
    """``old`` where the scalar ``keep`` is true, else ``new``, leaf by leaf."""
    return jax.tree.map(lambda o, n: jnp.where(keep, o, n), old, new)


def select_region(demo_set: DemoSet, region: str) -> DemoSet:
    """The tasks of ``region``: "all", or "left" (goal x < 0, the masked meta-imitation row)."""
    if region == "all":
        return demo_set
    keep = np.asarray(jax.vmap(lambda task: task.goal)(demo_set.task))[:, 0] < 0
    return jax.tree.map(lambda x: x[keep], demo_set)
