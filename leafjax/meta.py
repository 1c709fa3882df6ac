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
from leafjax.adapt import INNER_GRAD_CLIP, INNER_LR, init_alpha, make_adapt
from leafjax.config import Config
from leafjax.errors import ConfigError
from leafjax.losses import LOSS_HIDDEN, LOSSES
from leafjax.methods import Method, get_method
from leafjax.types import DemoSet, MetaParams, TrainState
from tasks.base import TaskFamily
from tasks.registry import check_name, make

POLICIES = ("mlp", "slots")
WEIGHT_DECAY = 1e-4  # AdamW's weight decay of the meta-parameters
META_GRAD_CLIP = 1.0  # global-norm clip of the meta-gradient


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
    """The pieces of one config, built once and shared by every algorithm: the policy, its
    adaptation (loss and inner loop), the meta-optimiser, and a fresh state."""

    def __init__(self, cfg: Config, family: TaskFamily):
        self.cfg = cfg
        self.family = family
        self.method = get_method(cfg.method)
        self.loss = LOSSES[loss_name(self.method, cfg)]
        self.layout = policy_layout(cfg, family)
        self.policy_mean = networks.make_policy(family.action_size, cfg.hidden, networks.MEAN_INIT_SCALE, self.layout)
        self.adapt = make_adapt(self.policy_mean, self.loss, INNER_GRAD_CLIP, cfg.first_order,
                                cfg.inner_min_action)
        self.optimizer = make_optimizer(cfg)

    def init_params(self, key: jax.Array) -> MetaParams:
        cfg, fam = self.cfg, self.family
        key_theta, key_phi = jax.random.split(key)
        theta = networks.init_policy(
            key_theta, fam.observation_size, fam.action_size, cfg.hidden, networks.MEAN_INIT_SCALE, cfg.init_log_std,
            self.layout,
        )
        phi = self.loss.init(key_phi, fam.observation_size, fam.action_size, LOSS_HIDDEN)
        return MetaParams(theta=theta, alpha=init_alpha(theta, cfg.inner_steps, INNER_LR), phi=phi)

    def init_state(self, seed: int) -> TrainState:
        key = jax.random.PRNGKey(seed)
        key_init, key_run = jax.random.split(key)
        params = self.init_params(key_init)
        return TrainState(
            params=params, opt_state=self.optimizer.init(params), key=key_run, step=jnp.zeros((), jnp.int32)
        )


def make_optimizer(cfg: Config) -> optax.GradientTransformation:
    """The meta-optimiser: the meta-gradient clipped to global norm ``META_GRAD_CLIP``, then AdamW at
    :func:`meta_lr_schedule`'s rate."""
    return optax.chain(
        optax.clip_by_global_norm(META_GRAD_CLIP),
        optax.adamw(meta_lr_schedule(cfg), weight_decay=WEIGHT_DECAY),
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


def select_region(demo_set: DemoSet, region: str) -> DemoSet:
    """The tasks of ``region``: "all", or "left" (goal x < 0, the masked meta-imitation row)."""
    if region == "all":
        return demo_set
    keep = np.asarray(jax.vmap(lambda task: task.goal)(demo_set.task))[:, 0] < 0
    return jax.tree.map(lambda x: x[keep], demo_set)
