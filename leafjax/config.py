"""The run configuration: frozen, typed, one source of defaults.  The CLIs are generated from it.

Shape-changing fields (hidden sizes, batch sizes, step counts) are static under jit; nothing
derived is written back into a config.  Presets live in :mod:`leafjax.presets`.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Any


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
    is; below 1 a slower demonstrator, e.g. Fig. 5's paced like the paper's trained one, README)"""
    expert_gain: float = 1.0
    """scales the expert's feedback gain, for families whose expert has one (point_nav: 3/s on the
    position error; others take only 1).  10 with ``expert_speed`` 1/3: the demonstrator commands its
    top speed on each axis until the last step's error, which it closes in one step, so its approach
    shows no slowing down before the goal (preset ``point_nav-perfect-slow-direct``, README)"""
    seed: int = 0
    """dataset seed (tasks, start states, flaw draws, noise; the bias direction too unless ``bias_seed``)"""
    bias_seed: int | None = None
    """biased: draw the offset's direction from this seed instead of ``seed``'s.  The paper holds the
    direction fixed through an experiment, so new tasks of a run's experiment (``experiments.fresh_tasks
    --keep-bias``) keep its run's bias; default: ``seed``'s"""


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
    mask_obs: tuple[int, ...] = ()
    """observation indices hidden from the policy (zeroed), e.g. for masked-state ablations"""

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
    """demo frames whose action norm is at most this are left out of the inner loss (0: every
    frame).  Once the demonstrator has stopped, its frames say only where it stopped, which a bias
    moves off the goal; the moving frames say which way it went (README, Fig. 4)"""
    first_order: bool = False
    """drop second-order terms of the meta-gradient (ablation only)"""
    loss_hidden: int = 64
    """hidden width of the learned adaptation loss (metric, critic and their linear-based kinds)"""

    # outer loop (PPO on the adapted policy)
    tasks_per_batch: int = 20
    """tasks per meta-batch"""
    shard_tasks: bool = True
    """split the task batch over the devices when there are several (tasks_per_batch must divide by their count)"""
    envs_per_task: int = 40
    """parallel episodes of each task's adapted policy per iteration"""
    n_meta: int = 100
    """AdamW steps per rollout batch, each re-adapting"""
    meta_lr: float = 0.01
    meta_lr_final: float = 1.0
    """the meta learning rate at the last iteration, as a fraction of meta_lr (cosine decay over the
    run's iterations x n_meta updates); 1.0 keeps it constant"""
    meta_lr_drop_at: int = 0
    """from this iteration on, the meta learning rate is ``meta_lr_drop`` times what it was (0: never).
    A step down once training success has plateaued: reacher's rose from 0.80 to 0.86 (README)"""
    meta_lr_drop: float = 1.0
    """the factor of that step down, in (0, 1]"""
    weight_decay: float = 1e-4
    meta_grad_clip: float = 1.0
    ppo_clip: float = 0.2
    target_kl: float = 0.0
    """PPO's early stop of the meta-updates (0: off, all n_meta always): once an update starts from
    params whose approximate KL from the rollout policy exceeds this, no more are taken that
    iteration.  Adam takes full-size steps even on a fully clipped batch's near-zero gradient, and
    large inner rates alpha magnify them (door leaf-metric's collapse, README, Table 2)"""
    entropy_coef: float = 0.01
    door_progress_cap: float = 1.0
    """the meta-training reward of a family with doors pays the goal handle's displacement up to this
    many times the success threshold (20 cm); at 1 it stops paying at success, and the learned door
    pulls stopped at 20-22 cm, their misses at a median 19.4-19.8 (README, Table 2).  Success stays >= 20 cm"""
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


def to_dict(cfg: Config) -> dict[str, Any]:
    return dataclasses.asdict(cfg)


# Fields added after datasets were named and table cells fingerprinted, at the value that leaves a
# dataset or a run as it was before: identities leave them out there, so no old name or cell changes.
ADDED_DATA_FIELDS = {"expert_speed": 1.0, "bias_seed": None, "expert_gain": 1.0}
ADDED_FIELDS = {"validation_fold": None, "door_progress_cap": 1.0, "warm_start": 0}
# Fields removed since, at the value older config.json files hold (any other value cannot be loaded).
REMOVED_FIELDS = {"critic_base": "l2", "init_from_loss": False, "init_from_log_std": True}


def _without_added(d: dict[str, Any], added: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in d.items() if k not in added or v != added[k]}


def data_identity(data: DataConfig) -> dict[str, Any]:
    """What names a dataset: its DataConfig's fields, less the added ones at their old value."""
    return _without_added(dataclasses.asdict(data), ADDED_DATA_FIELDS)


def identity(cfg: Config) -> dict[str, Any]:
    """What fingerprints a run's config: :func:`to_dict` less the added fields at their old value."""
    return {**_without_added(to_dict(cfg), ADDED_FIELDS), "data": data_identity(cfg.data)}


def from_dict(d: dict[str, Any]) -> Config:
    """Rebuilds a Config written by :func:`to_dict`; unknown keys are an error."""
    d = dict(d)
    for name, old in REMOVED_FIELDS.items():
        if name in d and d.pop(name) != old:
            raise ValueError(f"config field {name!r} was removed; this config sets it to a value no run takes now")
    data = DataConfig(**d.pop("data"))
    d["hidden"] = tuple(d["hidden"])
    d["mask_obs"] = tuple(d.get("mask_obs", ()))
    return Config(data=data, **d)


def canonical_json(d: dict[str, Any]) -> str:
    """The one JSON spelling of a config dict (sorted keys): what ``config.json`` holds and fingerprints hash."""
    return json.dumps(d, indent=2, sort_keys=True)


def to_json(cfg: Config) -> str:
    return canonical_json(to_dict(cfg))
