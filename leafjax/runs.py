"""Run directories as the commands find them: their config, their latest checkpoint, and whether a
config may resume one.  (The checkpoint format itself: :mod:`leafjax.checkpoint`.)"""

from __future__ import annotations

import dataclasses

import jax

from leafjax import checkpoint
from leafjax.config import Config, DataConfig
from leafjax.errors import ConfigError
from leafjax.meta import Learner, family_of
from leafjax.types import MetaParams


def require_run_dir(run_dir, what: str = "not a run directory written by train.py") -> None:
    """Bad input unless ``run_dir`` holds a run's config.json (before anything reads from it)."""
    if not checkpoint.config_path(run_dir).exists():
        raise ConfigError(f"{run_dir}: no config.json ({what})")


def latest_state(learner: Learner, run_dir, cfg: Config):
    """``run_dir``'s newest usable checkpoint as (state, step), for ``learner`` under ``cfg``."""
    mgr = checkpoint.manager(run_dir)
    state, step = checkpoint.restore_latest(mgr, learner.init_state(cfg.seed))
    if state is None:
        raise ConfigError(f"{run_dir}: no usable checkpoint under checkpoints/")
    return state, step


def latest_params(learner: Learner, run_dir, cfg: Config) -> tuple[MetaParams, int]:
    """``run_dir``'s meta-learned parameters (theta, alpha, phi) and their iteration: a shipped run's
    ``params/``, else its newest usable checkpoint's."""
    shipped = checkpoint.restore_params(run_dir, learner.init_params(jax.random.PRNGKey(cfg.seed)))
    if shipped is not None:
        return shipped
    state, step = latest_state(learner, run_dir, cfg)
    return state.params, step


def run_params(run_dir) -> tuple[Config, MetaParams]:
    """``run_dir``'s config and the meta-learned parameters (theta, alpha, phi) of its latest checkpoint."""
    cfg = checkpoint.read_config(run_dir)
    return cfg, latest_params(Learner(cfg, family_of(cfg)), run_dir, cfg)[0]


def changed_fields(a: Config, b: Config) -> list[str]:
    """Names of the fields where two configs differ (``data.*`` for the dataset's)."""
    out = [f.name for f in dataclasses.fields(Config) if f.name != "data" and getattr(a, f.name) != getattr(b, f.name)]
    out += [f"data.{f.name}" for f in dataclasses.fields(DataConfig) if getattr(a.data, f.name) != getattr(b.data, f.name)]
    return out


def run_config_changes(run_dir, cfg: Config, ignore=("iterations",)) -> list[str]:
    """The fields (``ignore`` aside) in which the run in ``run_dir`` was configured otherwise than ``cfg``;
    none where the folder holds no run yet.  A run dir is resumed only under its own config."""
    if not checkpoint.config_path(run_dir).exists():
        return []
    return [f for f in changed_fields(checkpoint.read_config(run_dir), cfg) if f not in ignore]
