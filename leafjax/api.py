"""The Python API (DESIGN §8), re-exported by ``leafjax``: what train.py and eval.py do, from Python.

    cfg = leafjax.preset("point_nav-biased", seed=0)
    leafjax.train(cfg, "runs/pn")
    proc = leafjax.load("runs/pn")
    policy = proc.adapt(leafjax.load_demos(proc.dataset, fold=4).task(0))
    action = policy(obs)
    report = leafjax.evaluate(proc, fold=4, episodes=200)

Each function is a thin layer over the pieces the commands use (:mod:`leafjax.trainer`,
:mod:`leafjax.evaluate`, :mod:`leafjax.dataset`); docs/api.md walks through it.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
from flax import struct

from leafjax.checkpoint import read_config
from leafjax.config import Config
from leafjax.dataset import fail, load_fold
from leafjax.evaluate import adapted_theta, eval_dataset, evaluate_procedure, learner_for, restore_params
from leafjax.meta import family_of
from leafjax.presets import get_preset
from leafjax.runs import require_run_dir
from leafjax.trainer import train_checked
from leafjax.types import Demos, DemoSet, MetaParams
from tasks.registry import make


def preset(name: str, **overrides) -> Config:
    """The named config (``python -m leafjax.presets`` lists them), with ``overrides`` replacing its fields."""
    return dataclasses.replace(get_preset(name), **overrides)


def train(cfg: Config, run_dir, quiet: bool = False) -> dict:
    """Meta-trains ``cfg`` into ``run_dir`` as ``train.py`` does (resuming a run of the same config
    there); returns the last iteration's metrics ({} for methods with no meta-training)."""
    return train_checked(cfg, run_dir, quiet)


@struct.dataclass(eq=False)  # compared and hashed as itself: jax.jit(policy) keys its cache on the callable
class Policy:
    """An adapted policy: ``policy(obs [..., obs]) -> mean action [..., act]``; a pytree, so it can be
    jitted and vmapped itself, or passed to a jitted function."""

    theta: Any  # the adapted policy parameters
    mean: Callable = struct.field(pytree_node=False)  # mean(theta, obs) -> action

    def __call__(self, obs: jax.Array) -> jax.Array:
        return self.mean(self.theta, obs)


# one compile per (config, inner-step count, demo shapes); the learner is static (cached per config)
_adapt = jax.jit(adapted_theta, static_argnums=(0, 3))


@dataclasses.dataclass(frozen=True)
class Procedure:
    """A meta-learned imitation procedure: the run's config and its checkpoint's θ, α, φ."""

    run_dir: Path
    config: Config
    params: MetaParams | None  # None for bc-few, which learns nothing before it sees demos
    iteration: int | None  # the checkpoint's meta-iteration

    @property
    def theta(self):
        return None if self.params is None else self.params.theta

    @property
    def alpha(self):
        return None if self.params is None else self.params.alpha

    @property
    def phi(self):
        return None if self.params is None else self.params.phi

    @property
    def dataset(self) -> Path:
        """The dataset folder the run trained on (eval.py's default); generated if absent."""
        return eval_dataset(self.config, family_of(self.config))

    def adapt(self, demos: Demos, inner_steps: int | None = None, key: jax.Array | None = None) -> Policy:
        """The policy this procedure makes from one task's ``demos`` (leaves ``[K, T, ...]``), with
        ``inner_steps`` inner steps (None: the run's own; 0: θ unchanged).  ``key`` seeds bc-few's
        initialisation (default: the run's seed)."""
        learner = learner_for(self.config)
        steps = self.config.inner_steps if inner_steps is None else inner_steps
        key = jax.random.PRNGKey(self.config.seed) if key is None else key
        return Policy(theta=_adapt(learner, self.params, demos, steps, key), mean=learner.policy_mean)


def load(run_dir) -> Procedure:
    """The procedure of ``run_dir`` (written by train.py, or a shipped checkpoints/ dir): its config and
    its newest intact checkpoint's parameters."""
    require_run_dir(run_dir)
    cfg = read_config(run_dir)
    params, (iteration,) = restore_params(learner_for(cfg), [run_dir], [cfg], log=lambda _: None)
    one = None if params is None else jax.tree.map(lambda x: x[0], params)  # the seed axis restore_params stacks
    return Procedure(run_dir=Path(run_dir), config=cfg, params=one, iteration=iteration)


@dataclasses.dataclass(frozen=True)
class DemoFold:
    """One fold of a dataset folder: its tasks, each with K demos."""

    path: Path
    fold: int
    tasks: DemoSet  # leaves [N, ...]

    @property
    def n_tasks(self) -> int:
        return self.tasks.n_tasks

    def task(self, i: int) -> Demos:
        """Task ``i``'s demos, leaves ``[K, T, ...]``: what :meth:`Procedure.adapt` takes."""
        return jax.tree.map(lambda x: x[i], self.tasks.demos)


def dataset_family(path) -> str:
    """The task family a dataset folder's metadata.json names (every other field is checked on loading)."""
    file = Path(path) / "metadata.json"
    try:
        return json.loads(file.read_text())["family"]
    except FileNotFoundError:
        fail(file, "metadata.json", "file not found")
    except (json.JSONDecodeError, KeyError, TypeError) as e:
        fail(file, "family", f"unreadable ({type(e).__name__}: {e})")


def load_demos(path, fold: int) -> DemoFold:
    """Loads and validates fold ``fold`` of the dataset folder ``path`` (docs/demos.md gives the format)."""
    return DemoFold(path=Path(path), fold=fold, tasks=load_fold(Path(path), fold, make(dataset_family(path))))


def evaluate(proc: Procedure, fold: int | None = None, episodes: int = 200, demos=None, inner_steps: int | None = None,
             seed: int = 0) -> dict:
    """The dict ``eval.py`` prints for ``proc``'s run: adapts on each task's demos of ``fold`` (None: the
    run's held-out fold) of the run's dataset, or of the folder ``demos``, and rolls out ``episodes``
    episodes with the mean action."""
    return evaluate_procedure(proc, fold, episodes, demos, inner_steps, seed)
