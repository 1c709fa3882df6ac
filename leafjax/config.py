"""The run configuration: frozen, typed, one source of defaults.  The CLIs are generated from it.

Shape-changing fields (hidden sizes, batch sizes, step counts) are static under jit; nothing
derived is written back into a config.  Presets live in :mod:`leafjax.presets`.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Any

from leafjax.errors import ConfigError


@dataclass(frozen=True)
class DataConfig:
    """Which demonstrations: a task family, a flaw and its parameters, and the dataset size."""

    family: str = "point_nav"
    """task family (see `python -m leafjax.presets`), or the import path of your own, module:Class"""
    flaw: str = "biased"
    """perfect | biased | noisy | truncated | gesture | mixed (see `python -m leafjax.presets`)"""
    bias: float = 0.10
    """biased: length of the aim offset (m); its direction is drawn once per dataset"""
    action_noise: float = 0.1
    """noisy: std of the Gaussian noise added to each executed action (action units)"""
    aim_noise: float = 0.02
    """noisy: std of a random per-demo aim offset (m)"""
    steps_left: int = 30
    """truncated: demo steps kept from the start; the rest is padded and masked"""
    n_tasks: int = 1000
    """tasks in the dataset, split by task into 5 folds"""
    n_demos: int = 4
    """demonstrations per task"""
    expert_speed: float = 1.0
    """the demonstrator's pace: each action it commands is scaled by this (1: the scripted expert as
    is; below 1 a slower demonstrator)"""
    expert_gain: float = 1.0
    """scales the expert's feedback gain, for families whose expert has one (point_nav: 3/s on the
    position error; others take only 1)"""
    seed: int = 0
    """dataset seed (tasks, start states, flaw draws, noise; the bias direction too unless ``bias_seed``)"""
    bias_seed: int | None = None
    """biased: draw the offset's direction from this seed instead of ``seed``'s, so that new tasks of an
    experiment (``experiments.fresh_tasks --keep-bias``) keep its bias; default: ``seed``'s"""


@dataclass(frozen=True)
class Config:
    """One training run of a method on a dataset."""

    data: DataConfig = field(default_factory=DataConfig)
    method: str = "leaf-l2"
    """the method to train (listed by `python -m leafjax.presets`)"""
    seed: int = 0
    """training seed (initialisation, task batches, rollouts)"""
    iterations: int = 100
    """meta-iterations (each: adapt, roll out, n_meta updates)"""
    heldout_fold: int = 4
    """the fold never used for training; eval.py's default fold"""
    validation_fold: int | None = None
    """a second fold kept out of training, to choose settings on (`eval.py RUN --fold K`) without
    looking at the held-out fold; none by default (training on the other four)"""

    # policy
    policy: str = "mlp"
    """mlp: a tanh MLP of the observation | slots: one MLP per target slot (shared weights) mixed by
    learned slot scores (families whose observation lists targets: point_nav, reacher; docs/method.md)"""
    hidden: tuple[int, ...] = (64, 64, 64, 64)
    """policy MLP hidden sizes (tanh)"""
    mean_init_scale: float = 0.01
    """scale of the mean head's initial weights"""
    init_log_std: float = -1.0
    """initial log-std of the Gaussian policy"""

    init_from: str = ""
    """a run directory whose latest theta (log-std included) starts this run; alpha, phi and the
    optimiser start fresh.  ``{seed}`` in it is replaced by the run's seed (one source run per seed)"""
    warm_start: int = 0
    """iterations of meta-imitation trained first, into the run dir's ``warm_start/``; its theta (at this
    run's ``init_log_std``), alpha and linear loss (the base of leaf-critic's or leaf-metric's) start the
    run (0: none; leafjax/start.py)"""

    # inner loop (the learned imitation procedure)
    inner_steps: int = 4
    """inner SGD steps; step k uses demo k mod n_demos"""
    inner_lr: float = 0.05
    """initial value of every per-parameter inner learning rate alpha"""
    inner_grad_clip: float = 1.0
    """global-norm clip of each inner gradient"""
    inner_min_action: float = 0.0
    """demo frames whose action norm is at most this are left out of the inner loss (0: every frame)"""
    first_order: bool = False
    """drop second-order terms of the meta-gradient (ablation only)"""
    loss_hidden: int = 64
    """hidden width of the learned adaptation loss (metric, critic and their linear-based kinds)"""

    # outer loop (PPO on the adapted policy)
    tasks_per_batch: int = 20
    """tasks per meta-batch; with several devices it is split over them, so it must divide by their count"""
    envs_per_task: int = 40
    """parallel episodes of each task's adapted policy per iteration"""
    n_meta: int = 100
    """AdamW steps per rollout batch, each re-adapting"""
    meta_lr: float = 0.01
    """AdamW's learning rate at the first meta-update (``leafjax.meta.meta_lr_schedule``)"""
    meta_lr_final: float = 1.0
    """the meta learning rate at the last update, as a fraction of meta_lr (cosine decay over the
    run's iterations x n_meta updates); 1.0 keeps it constant"""
    meta_lr_scales: tuple[tuple[int, float], ...] = ()
    """(iteration, factor) pairs: from that iteration on, the meta learning rate is multiplied by the
    factor, in (0, 1] (optax's piecewise-constant boundaries and scales, counted in iterations)"""
    weight_decay: float = 1e-4
    meta_grad_clip: float = 1.0
    ppo_clip: float = 0.2
    entropy_coef: float = 0.01
    gamma: float = 0.995
    gae_lambda: float = 0.97
    baseline_reg: float = 1e-3
    """ridge coefficient of the per-task linear feature baseline"""

    # behaviour cloning (bc-few baseline)
    bc_steps: int = 500
    """bc-few: Adam steps on each task's demos"""
    bc_lr: float = 3e-3
    bc_many_steps: int = 3000
    """bc-many: Adam steps on minibatches of every training demo"""
    bc_batch: int = 2048
    """bc-many: demo steps per minibatch"""

    # bookkeeping
    checkpoint_every: int = 10
    """iterations between checkpoints (and one at the end)"""
    keep_checkpoints: int = 3
    """newest checkpoints kept on disk (older ones are deleted)"""
    data_dir: str = "data"
    """where datasets are generated and cached"""
    demos: str = ""
    """a dataset folder to use instead of generating one from `data` (its family must be data.family;
    its format: docs/demos.md); stored in config.json, so eval.py adapts on it by default"""


VERSION = 3
"""The layout of ``config.json``: 1 (no ``version`` key) had ``mask_obs``, ``shard_tasks``, ``target_kl``,
``door_progress_cap`` and the step-down ``meta_lr_drop_at`` / ``meta_lr_drop``; 2 had ``critic_base``,
``init_from_loss`` and ``init_from_log_std``; :func:`from_dict` upgrades both."""


def to_dict(cfg: Config) -> dict[str, Any]:
    """Every field, and the layout's ``version``."""
    return {"version": VERSION, **dataclasses.asdict(cfg)}


def _non_default(obj) -> dict[str, Any]:
    """The fields of a config dataclass that differ from their defaults."""
    default = type(obj)()
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)
            if f.name != "data" and getattr(obj, f.name) != getattr(default, f.name)}


# Identities hash only what differs from the defaults: a field added at a default that leaves
# behaviour as it was, or removed at such a value, renames no dataset and marks no table cell stale.
# A default is code, as a family's expert is: changing one changes every config that leaves it
# alone, so it needs the dataset SCHEMA_VERSION (leafjax.dataset) bumped.
def data_identity(data: DataConfig) -> dict[str, Any]:
    """What names a dataset: its DataConfig's fields that differ from the defaults."""
    return _non_default(data)


def identity(cfg: Config) -> dict[str, Any]:
    """What fingerprints a run's config: its fields that differ from the defaults, and its data's."""
    return {**_non_default(cfg), "data": data_identity(cfg.data)}


def _no_change(field_name: str, value, now, version: int = 1) -> None:
    if value != now:
        raise ConfigError(f"config.json of version {version}: {field_name}={value!r} has no equivalent in version "
                          f"{VERSION}, which behaves as {field_name}={now!r}")


def _door_progress_cap_now(family: str) -> float:
    """The door reward's cap that ``family`` has now: its own config's (tasks.gripper.GripperConfig), 1 without doors."""
    from tasks.registry import constructor  # only to read a version-1 dict: the configs sit below the families

    cls = constructor(family)
    return cls.default_config().door_progress_cap if getattr(cls, "n_doors", 0) else 1.0


def _upgrade_v1(d: dict[str, Any]) -> dict[str, Any]:
    """A version-1 dict in version 2's layout; a removed field must hold the value version 2 acts on."""
    d = dict(d)
    for name, now in (("target_kl", 0.0), ("shard_tasks", True)):
        _no_change(name, d.pop(name, now), now)
    _no_change("mask_obs", list(d.pop("mask_obs", [])), [])
    now = _door_progress_cap_now(d["data"]["family"])
    _no_change("door_progress_cap", d.pop("door_progress_cap", 1.0), now)
    at, factor = d.pop("meta_lr_drop_at", 0), d.pop("meta_lr_drop", 1.0)
    d["meta_lr_scales"] = [[at, factor]] if at > 0 and factor != 1.0 else []
    return d


def _upgrade_v2(d: dict[str, Any]) -> dict[str, Any]:
    """A version-2 dict in version 3's layout: the init-from options replaced by the warm start, each
    removed field at the value version 3 acts on."""
    d = dict(d)
    for name, now in (("critic_base", "l2"), ("init_from_loss", False), ("init_from_log_std", True)):
        _no_change(name, d.pop(name, now), now, version=2)
    return d


def from_dict(d: dict[str, Any]) -> Config:
    """Rebuilds a Config written by :func:`to_dict` (an older version upgraded); unknown keys are an error."""
    d = dict(d)
    version = d.pop("version", 1)
    if version > VERSION:
        raise ConfigError(f"config version {version}: written by a newer leafjax (this one reads up to {VERSION})")
    if version == 1:
        d = _upgrade_v1(d)
    if version <= 2:
        d = _upgrade_v2(d)
    data = DataConfig(**d.pop("data"))
    d["hidden"] = tuple(d["hidden"])
    d["meta_lr_scales"] = tuple(tuple(pair) for pair in d.get("meta_lr_scales", ()))
    return Config(data=data, **d)


def canonical_json(d: dict[str, Any]) -> str:
    """The one JSON spelling of a config dict (sorted keys): what ``config.json`` holds and fingerprints hash."""
    return json.dumps(d, indent=2, sort_keys=True)


def to_json(cfg: Config) -> str:
    return canonical_json(to_dict(cfg))
