"""Where a run's first state comes from: a fresh init, or the run's own warm-start stage (``--warm-start N``).

A warm start is a recipe with two stages in one run dir: ``N`` iterations of meta-imitation into
``RUN/warm_start/`` first, then the run's LeaF method from that stage's whole procedure (its theta at
this run's initial log-std, its inner rates alpha, and its linear adaptation loss as the base of the
learned loss), so that the first LeaF iterations adapt as meta-imitation did.  Both stages resume.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp

from leafjax.config import Config
from leafjax.errors import ConfigError
from leafjax.meta import LINEAR_BASED, Learner, loss_name
from leafjax.methods import get_method
from leafjax.runs import require_run_dir, run_config_changes, run_params

WARM_START_DIR = "warm_start"
# A warm-started preset's meta lr and initial policy noise are its second stage's (fine-tuning a trained
# procedure); its first stage trains at their defaults.
SECOND_STAGE_FIELDS = ("meta_lr", "init_log_std")


def warm_start_config(cfg: Config) -> Config:
    """The first stage of a warm-started ``cfg``: meta-imitation for ``cfg.warm_start`` iterations on the
    same data, policy and inner loop."""
    defaults = Config()
    return dataclasses.replace(cfg, method="meta-imitation", iterations=cfg.warm_start, warm_start=0,
                               **{f: getattr(defaults, f) for f in SECOND_STAGE_FIELDS})


def takes_warm_start(method: str) -> bool:
    """Whether ``method``'s learned loss has a linear base to take a meta-imitation stage's loss."""
    return (get_method(method).loss or "l2") in LINEAR_BASED


def check_warm_start(cfg: Config) -> None:
    """A warm start needs a LeaF method whose learned loss has a linear base to take meta-imitation's loss."""
    if cfg.warm_start < 0:
        raise ConfigError(f"--warm-start {cfg.warm_start}: must be 0 (none) or a number of iterations")
    if cfg.warm_start and not takes_warm_start(cfg.method):
        raise ConfigError(f"--warm-start {cfg.warm_start}: only leaf-critic and leaf-metric start from a "
                          f"meta-imitation stage (method {cfg.method})")


def warm_start_dir(run_dir) -> Path:
    return Path(run_dir) / WARM_START_DIR


def check_stage_dir(stage_dir: Path, stage_cfg: Config) -> None:
    """A warm-start stage resumes only under its own config."""
    diff = run_config_changes(stage_dir, stage_cfg)
    if diff:
        raise ConfigError(f"{stage_dir} holds a warm-start stage of another config ({', '.join(diff)}); "
                          "use a new --run-dir")


def same_shapes(a, b) -> bool:
    """Whether two pytrees have the same structure and leaf shapes."""
    return jax.tree.map(jnp.shape, a) == jax.tree.map(jnp.shape, b)


def source_theta(learner: Learner, cfg: Config, source: Path, fresh):
    """The source run's config and parameters, once its policy is known to have this run's shapes."""
    require_run_dir(source, "no warm-start stage trained")
    source_cfg, src = run_params(source)
    if not same_shapes(src.theta, fresh.theta):
        raise ConfigError(f"{source}: its policy does not match this run's (policy={cfg.policy}, hidden={cfg.hidden}, "
                          f"{learner.family.name} observation/action sizes); a warm start needs the same policy shape")
    return source_cfg, src


def linear_based_phi(source: Path, source_loss: str, phi, theirs):
    """This run's starting phi: the source's linear loss as the base of a ``critic-linear`` Q or a
    ``metric-linear`` residual (its MLP keeps its fresh init, whose output is 0)."""
    if source_loss != "linear" or "linear" not in phi:
        raise ConfigError(f"{source}: its adaptation loss ({source_loss}) cannot be the linear base of this run's")
    return {**phi, "linear": theirs}


def warm_started(learner: Learner, cfg: Config, stage_dir: Path, state):
    """``state`` with the warm-start stage's theta (at this run's log-std), alpha and linear loss."""
    source_cfg, src = source_theta(learner, cfg, stage_dir, state.params)
    theta = {**src.theta, "log_std": state.params.theta["log_std"]}
    phi = linear_based_phi(stage_dir, loss_name(get_method(source_cfg.method), source_cfg), state.params.phi, src.phi)
    if not same_shapes(phi, state.params.phi):
        raise ConfigError(f"{stage_dir}: its adaptation loss has other shapes than this run's")
    return state.params.replace(theta=theta, alpha=src.alpha, phi=phi)


def initial_state(learner: Learner, cfg: Config, run_dir=None):
    """A seed's fresh state: with ``cfg.warm_start``, from the stage trained in ``run_dir``'s
    ``warm_start/`` (:func:`warm_started`)."""
    check_warm_start(cfg)
    state = learner.init_state(cfg.seed)
    if not cfg.warm_start:
        return state
    if run_dir is None:
        raise ConfigError("--warm-start: the run's directory holds its first stage; none was given")
    params = warm_started(learner, cfg, warm_start_dir(run_dir), state)
    return state.replace(params=params, opt_state=learner.optimizer.init(params))
