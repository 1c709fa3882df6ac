"""Held-out evaluation: adapt on each task's demos, roll the adapted policy out, count successes.

Episodes use the policy's mean action (the deterministic policy); episode ``e`` is of task
``e mod N`` with its own start state, so any number of episodes can be drawn from a fold.
"""

from __future__ import annotations

import functools
import math
import sys
import types
from pathlib import Path

import jax
import jax.numpy as jnp

from leafjax import checkpoint, progress
from leafjax.algorithms import algorithm
from leafjax.dataset import HELDOUT_FOLD, N_FOLDS, dataset_path, load_fold, read_metadata
from leafjax.demos import bias_as_trained
from leafjax.errors import ConfigError
from leafjax.meta import Learner, family_of
from leafjax.rollout import rollout
from leafjax.runs import changed_fields, latest_params, require_run_dir
from leafjax.types import Demos, DemoSet, stack

EVAL_CHUNK = 50  # episodes per jitted call (one compile for all; the progress bar moves per chunk)
# Config fields that only shape meta-training, not the adapted policy evaluated from a checkpoint: runs
# that differ in these alone (seeds of a cell, one stopped sooner) evaluate together.
TRAINING_ONLY = frozenset({"seed", "iterations"})


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (95% for z = 1.96)."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def adapted_theta(learner: Learner, params, demos: Demos, inner_steps: int, key: jax.Array):
    """The policy the run's method makes from one task's demos ``[K, T, ...]`` (:mod:`leafjax.algorithms`)."""
    return algorithm(learner.cfg.method).adapt(learner, params, demos, inner_steps, key)


def episode_fn(learner: Learner, n_tasks: int, episodes: int, counts: tuple[int, ...]):
    """``fn(params, seed_key, key, demo_set, ep) -> success [len(ep), len(counts)]`` of the policies
    adapted with each inner-step count (deterministic) in the episodes ``ep`` (indices in ``range(episodes)``).

    Episode e is of task e mod N with a start state from ``key``; ``seed_key`` (the run's seed)
    initialises the from-scratch BC policies.  The demos are an argument, not a constant, so one
    compile serves every dataset of the same shapes (the sweeps); so does ``ep``, so that the
    episodes can be run in chunks under a progress bar.  The counts' policies roll out from the
    same start state, batched in one program (one compile of the physics for all counts).
    """
    fam = learner.family

    def one(params, demo_set, i, key_roll, key_init):
        demos = jax.tree.map(lambda x: x[i], demo_set.demos)
        task = jax.tree.map(lambda x: x[i], demo_set.task)
        roll = lambda theta: rollout(fam, learner.policy_mean, theta, task, key_roll, 1, deterministic=True).success[0]
        thetas = [adapted_theta(learner, params, demos, k, key_init) for k in counts]
        if len(thetas) == 1:  # one policy, no batch axis: the program a single count always had
            return roll(thetas[0])[None]
        return jax.vmap(roll)(stack(thetas))

    def run(params, seed_key, key, demo_set, ep):
        keys_roll = jax.random.split(key, episodes)[ep]
        keys_init = jax.random.split(seed_key, episodes)[ep]
        return jax.vmap(one, (None, None, 0, 0, 0))(params, demo_set, ep % n_tasks, keys_roll, keys_init)

    return run


def episode_successes(learner: Learner, params, demo_set: DemoSet, episodes: int, counts: tuple[int, ...], key):
    """Success ``[episodes, len(counts)]`` of one run's adapted policies (see :func:`episode_fn`)."""
    fn = episode_fn(learner, demo_set.n_tasks, episodes, counts)
    return jax.jit(fn)(params, jax.random.PRNGKey(learner.cfg.seed), key, demo_set, jnp.arange(episodes))


@functools.cache
def _seeds_fn(learner: Learner, n_tasks: int, episodes: int, counts: tuple[int, ...], stacked: bool):
    fn = episode_fn(learner, n_tasks, episodes, counts)
    return jax.jit(jax.vmap(fn, (0 if stacked else None, 0, None, None, None)))


def summarise(successes) -> dict:
    n = int(successes.shape[0])
    k = int(successes.sum())
    lo, hi = wilson_interval(k, n)
    return {"episodes": n, "successes": k, "success_rate": k / n, "ci95": [round(lo, 4), round(hi, 4)]}


@functools.cache
def learner_for(cfg) -> Learner:
    """One Learner per config, so repeated evaluations reuse their compiled functions."""
    return Learner(cfg, family_of(cfg))


def checkpoint_dir(run_dir, step: int) -> Path:
    """Where a run's parameters of iteration ``step`` are read from: a shipped run's ``params/``, else
    ``checkpoints/STEP``."""
    shipped = checkpoint.params_path(run_dir)
    return shipped if shipped.exists() else Path(run_dir).absolute() / "checkpoints" / str(step)


def restore_params(learner: Learner, run_dirs, cfgs, log=print):
    """The runs' meta-parameters, stacked on a leading seed axis (None for a method that trains none,
    bc-few), and the iteration of the checkpoint each came from."""
    if not algorithm(learner.cfg.method).trains:
        return None, [None] * len(run_dirs)
    states, used = [], []
    for d, c in zip(run_dirs, cfgs):
        params, step = latest_params(learner, d, c)
        where = checkpoint_dir(d, step)
        log(f"using checkpoint {where} (iteration {step})")
        states.append(params)
        used.append(step)
    return stack(states), used


def eval_dataset(cfg, family, demos_path=None) -> Path:
    """The dataset an evaluation adapts on: ``demos_path`` when given (eval.py --demos), else the run's
    own (its ``cfg.demos``, else the one its ``cfg.data`` names)."""
    return Path(demos_path) if demos_path else dataset_path(cfg, family)


def evaluate_runs(run_dirs, fold=None, demos_path=None, episodes: int = 200, inner_steps=None, seed: int = 0,
                  log=print) -> list[dict]:
    """Evaluates runs of one config that differ only in ``TRAINING_ONLY`` fields (their seed, say), in
    one vmapped call: a result per run.  ``inner_steps`` None: the runs' own count."""
    return evaluate_runs_at_steps(run_dirs, (inner_steps,), fold, demos_path, episodes, seed, log)[0]


def evaluate_runs_at_steps(run_dirs, steps, fold=None, demos_path=None, episodes: int = 200, seed: int = 0,
                           log=print) -> list[list[dict]]:
    """:func:`evaluate_runs` for each inner-step count in ``steps`` (None: the runs' own), in one
    program: the policies adapted with each count start from the same states.  ``[count][run]``."""
    for d in run_dirs:
        require_run_dir(d)
    cfgs = [checkpoint.read_config(d) for d in run_dirs]
    cfg = cfgs[0]
    if any(not set(changed_fields(cfg, c)) <= TRAINING_ONLY for c in cfgs):
        raise ConfigError(f"runs evaluated together must differ only in {' and '.join(sorted(TRAINING_ONLY))}")
    fold = HELDOUT_FOLD if fold is None else fold
    if not 0 <= fold < N_FOLDS:
        raise ConfigError(f"--fold {fold}: folds are 0..{N_FOLDS - 1}")
    if episodes < 1:
        raise ConfigError(f"--episodes {episodes}: must be at least 1")
    family = family_of(cfg)
    learner = learner_for(cfg)
    alg = algorithm(cfg.method)
    counts = tuple(cfg.inner_steps if k is None else k for k in steps)
    if not counts:
        raise ConfigError("--inner-steps: give at least one count")
    for k in counts:
        if not 0 <= k <= cfg.inner_steps and alg.meta_learned:
            raise ConfigError(f"--inner-steps {k}: the run meta-learned rates for 0..{cfg.inner_steps} steps")

    params, used = restore_params(learner, run_dirs, cfgs, log)
    path = eval_dataset(cfg, family, demos_path)
    meta = read_metadata(path, family)
    as_trained = None if cfg.demos else bias_as_trained(cfg.data, meta, family.goal_dim)  # given: unknown
    if as_trained is False:
        log(f"note: {path}'s biased demos aim with another offset than the run's training data (another "
            "experiment's demonstrator; fresh_tasks --keep-bias records new tasks with the run's)")
    demo_set = load_fold(path, fold, family)
    fn = _seeds_fn(learner, demo_set.n_tasks, episodes, counts, params is not None)
    seed_keys = jnp.stack([jax.random.PRNGKey(c.seed) for c in cfgs])
    key = jax.random.PRNGKey(seed)
    # fn gives [runs, episodes, counts]; the chunks run along the episodes
    successes = progress.map_chunks(lambda ep: jnp.moveaxis(fn(params, seed_keys, key, demo_set, ep), 1, 0), episodes,
                                    EVAL_CHUNK, desc=f"evaluating {cfg.method} on {family.name}", unit="episode")
    return [
        [
            {
                "task": family.name,
                "method": cfg.method,
                "flaw": meta["flaw"],
                "fold": fold,
                "heldout": fold == HELDOUT_FOLD,
                "validation": fold == cfg.validation_fold,
                "demos": str(path),
                "tasks": demo_set.n_tasks,
                "bias_as_trained": as_trained,
                "inner_steps": k,
                "adaptation": alg.describe(cfg, k),
                "checkpoint_iteration": used[i],
                "train_seed": c.seed,
                "seed": seed,
                "deterministic_policy": True,
                **summarise(successes[:, i, j]),
            }
            for i, c in enumerate(cfgs)
        ]
        for j, k in enumerate(counts)
    ]


def evaluate_procedure(proc, fold: int | None = None, episodes: int = 200, demos=None, inner_steps: int | None = None,
                       seed: int = 0) -> dict:
    """:func:`leafjax.api.evaluate`: the dict ``eval.py`` prints for the run of ``proc`` (a
    :class:`leafjax.api.Procedure`)."""
    return evaluate_runs([proc.run_dir], fold, demos, episodes, inner_steps, seed, log=lambda _: None)[0]


class _CallableModule(types.ModuleType):
    """``leafjax.evaluate(proc, ...)`` is the API's evaluate (DESIGN §8), and ``leafjax.evaluate`` is also
    this module: importing a submodule binds it as its package's attribute, over any function of the
    same name.  So the module itself is callable, as :func:`leafjax.api.evaluate` is."""

    def __call__(self, proc, *args, **kwargs) -> dict:
        return evaluate_procedure(proc, *args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
