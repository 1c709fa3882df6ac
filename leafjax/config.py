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
    steps_left: int = 30
    """truncated: demo steps kept from the start; the rest is padded and masked"""
    n_tasks: int = 1000
    """tasks in the dataset, split by task into 5 folds"""
    n_demos: int = 4
    """demonstrations per task"""
    expert_speed: float = 1.0
    """the demonstrator's pace: each action it commands is scaled by this (1: the scripted expert as is)"""
    expert_gain: float = 1.0
    """scales the expert's feedback gain, for families whose expert has one (point_nav's; others take only 1)"""
    seed: int = 0
    """dataset seed (tasks, start states, flaw draws, noise; the bias direction too unless ``bias_seed``)"""
    bias_seed: int | None = None
    """biased: the seed of the offset's direction instead of ``seed`` (new tasks that keep an experiment's bias)"""


@dataclass(frozen=True)
class Config:
    """One training run of a method on a dataset."""

    data: DataConfig = field(default_factory=DataConfig)
    """the demonstrations the run trains on"""
    method: str = "leaf-l2"
    """the method to train (listed by `python -m leafjax.presets`)"""
    seed: int = 0
    """training seed (initialisation, task batches, rollouts)"""
    iterations: int = 100
    """meta-iterations (each: adapt, roll out, n_meta updates)"""
    validation_fold: int | None = None
    """a fold kept out of training besides the held-out one (``leafjax.dataset.HELDOUT_FOLD``), to choose settings on"""

    # policy
    policy: str = "mlp"
    """mlp: a tanh MLP of the observation | slots: one MLP per target slot, mixed by learned scores (docs/method.md)"""
    hidden: tuple[int, ...] = (64, 64, 64, 64)
    """policy MLP hidden sizes (tanh)"""
    init_log_std: float = -1.0
    """initial log-std of the Gaussian policy"""

    warm_start: int = 0
    """iterations of meta-imitation trained first (into ``warm_start/``) whose procedure starts the run (0: none)"""

    # inner loop (the learned imitation procedure)
    inner_steps: int = 4
    """inner SGD steps; step k uses demo k mod n_demos"""
    inner_min_action: float = 0.0
    """demo frames whose action norm is at most this are left out of the inner loss (0: every frame)"""
    first_order: bool = False
    """drop second-order terms of the meta-gradient (ablation only)"""

    # outer loop (PPO on the adapted policy)
    tasks_per_batch: int = 20
    """tasks per meta-batch (split over the devices, so a multiple of their count)"""
    envs_per_task: int = 40
    """parallel episodes of each task's adapted policy per iteration"""
    n_meta: int = 100
    """AdamW steps per rollout batch, each re-adapting"""
    meta_lr: float = 0.01
    """AdamW's learning rate at the first meta-update (``leafjax.meta.meta_lr_schedule``)"""
    meta_lr_final: float = 1.0
    """the meta lr at the last update as a fraction of meta_lr, cosine-decayed to it (1.0: constant)"""
    meta_lr_scales: tuple[tuple[int, float], ...] = ()
    """(iteration, factor) pairs: from that iteration on the meta lr is multiplied by the factor, in (0, 1]"""
    entropy_coef: float = 0.01
    """weight of the policy-entropy bonus in LeaF's PPO objective"""

    # behaviour cloning (bc-few baseline)
    bc_steps: int = 500
    """bc-few: Adam steps on each task's demos"""

    # bookkeeping
    checkpoint_every: int = 10
    """iterations between checkpoints (and one at the end)"""
    data_dir: str = "data"
    """where datasets are generated and cached"""
    demos: str = ""
    """a dataset folder (docs/demos.md) of ``data.family`` to use instead of generating one from ``data``"""


VERSION = 4
"""The layout of ``config.json``: 1 (no ``version`` key) had ``mask_obs``, ``shard_tasks``, ``target_kl``,
``door_progress_cap`` and the step-down ``meta_lr_drop_at`` / ``meta_lr_drop``; 2 had ``critic_base``,
``init_from_loss`` and ``init_from_log_std``; 3 had the fields of :data:`V3_CONSTANTS`, ``keep_checkpoints``
and ``init_from``; :func:`from_dict` upgrades each."""

# Version 4 made these version-3 fields constants of the modules that use them, at these values (their
# version-3 defaults; tests/test_ship.py checks each against its constant): ``data.`` ones are DataConfig's.
V3_CONSTANTS = {
    "mean_init_scale": 0.01, "inner_lr": 0.05, "inner_grad_clip": 1.0, "loss_hidden": 64,  # networks, adapt, losses
    "weight_decay": 1e-4, "meta_grad_clip": 1.0,  # meta
    "ppo_clip": 0.2, "gamma": 0.995, "gae_lambda": 0.97, "baseline_reg": 1e-3,  # ppo
    "bc_lr": 3e-3, "bc_many_steps": 3000, "bc_batch": 2048,  # bc
    "heldout_fold": 4,  # dataset
    "data.action_noise": 0.1, "data.aim_noise": 0.02,  # demos
}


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


def _upgrade_v3(d: dict[str, Any], version: int = 3) -> dict[str, Any]:
    """A version-3 dict in version 4's layout: each field made a constant at the constant's value, and
    ``init_from`` (replaced by the warm start) unset.  ``keep_checkpoints`` drops at any value: how many
    checkpoints a run kept on disk changes nothing it computed (version 4 keeps ``checkpoint.KEEP_CHECKPOINTS``)."""
    d, data = dict(d), dict(d["data"])
    for name, now in (*V3_CONSTANTS.items(), ("init_from", "")):
        within, key = (data, name[5:]) if name.startswith("data.") else (d, name)
        _no_change(name, within.pop(key, now), now, version)
    d.pop("keep_checkpoints", None)
    return {**d, "data": data}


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
    if version <= 3:
        d = _upgrade_v3(d, version)
    data = DataConfig(**d.pop("data"))
    d["hidden"] = tuple(d["hidden"])
    d["meta_lr_scales"] = tuple(tuple(pair) for pair in d.get("meta_lr_scales", ()))
    return Config(data=data, **d)


def canonical_json(d: dict[str, Any]) -> str:
    """The one JSON spelling of a config dict (sorted keys): what ``config.json`` holds and fingerprints hash."""
    return json.dumps(d, indent=2, sort_keys=True)


def to_json(cfg: Config) -> str:
    return canonical_json(to_dict(cfg))
