"""Shared pieces of the paper's experiments: train a method under seeds, evaluate, aggregate."""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np

from leafjax.config import Config
from leafjax.dataset import dataset_path
from leafjax.evaluate import evaluate_runs, wilson_interval
from leafjax.trainer import train_seeds
from tasks.registry import make

RESULTS = Path("results")


def adapted_episodes(run_dir, episodes: int, measure, demos_path=None, fold=None, inner_steps=None, action_stds=None):
    """Runs ``measure(learner, theta', task, traj, demos)`` on ``episodes`` mean-action episodes of a run's
    adapted policy (episode e on task e mod N of the fold, as eval.py deals them; default: the run's
    held-out fold of its own demos) and returns its outputs as numpy arrays ``[episodes, ...]``.
    ``learner_for`` names the config.
    ``inner_steps``: the adaptation's step count (default: the run's).  ``action_stds`` (a list): each
    episode's adapted policy also samples its actions with each of these standard deviations in place
    of its own (as PPO's rollouts explore), from the same start state; the outputs are then
    ``[1 + stds, episodes, ...]``, the mean action's first."""
    import jax
    import jax.numpy as jnp

    from leafjax.checkpoint import read_config
    from leafjax.dataset import HELDOUT_FOLD, load_fold
    from leafjax.evaluate import adapted_theta, eval_dataset, learner_for, restore_params
    from leafjax.rollout import rollout

    cfg = read_config(run_dir)
    learner = learner_for(cfg)
    params, _ = restore_params(learner, [run_dir], [cfg], log=lambda *_: None)
    params = jax.tree.map(lambda x: x[0], params)  # None for bc-few: adapted_theta fits from scratch
    data = load_fold(eval_dataset(cfg, learner.family, demos_path),
                     HELDOUT_FOLD if fold is None else fold, learner.family)
    steps = cfg.inner_steps if inner_steps is None else inner_steps

    def one(i, key):
        demos, task = jax.tree.map(lambda x: x[i], (data.demos, data.task))
        theta = adapted_theta(learner, params, demos, steps, key)  # every method, as eval.py
        traj = rollout(learner.family, learner.policy_mean, theta, task, key, 1, deterministic=True)
        out = measure(learner, theta, task, traj, demos)
        if action_stds is None:
            return out

        def sampled(log_std):  # the same adapted theta, its std replaced
            th = {**theta, "log_std": jnp.full_like(theta["log_std"], log_std)}
            return measure(learner, th, task, rollout(learner.family, learner.policy_mean, th, task, key, 1), demos)

        noisy = jax.vmap(sampled)(jnp.log(jnp.asarray(action_stds, jnp.float32)))
        return jax.tree.map(lambda a, b: jnp.concatenate([a[None], b]), out, noisy)

    idx = jnp.arange(episodes) % data.n_tasks
    out = jax.jit(jax.vmap(one))(idx, jax.random.split(jax.random.PRNGKey(0), episodes))
    if action_stds is not None:
        out = jax.tree.map(lambda x: jnp.moveaxis(x, 1, 0), out)
    return tuple(np.asarray(x) for x in out)


def seed_dirs(root: Path, seeds) -> list[Path]:
    return [Path(root) / f"seed{s}" for s in seeds]


def record_dataset(cfg: Config) -> Path:
    """``cfg``'s dataset folder, recorded first if it is not there yet."""
    return dataset_path(cfg, make(cfg.data.family))


def train_method(cfg: Config, seeds, root: Path, quiet: bool = True) -> tuple[list[Path], float]:
    """Trains ``cfg`` under every seed (one vmapped run); returns the run dirs and the wall time."""
    dirs = seed_dirs(root, seeds)
    record_dataset(cfg)  # outside the timing
    t = time.perf_counter()
    train_seeds(cfg, list(seeds), dirs, quiet=quiet)
    return dirs, time.perf_counter() - t


def evaluate_seeds(dirs, episodes: int, **kw) -> list[dict]:
    return evaluate_runs(dirs, episodes=episodes, log=lambda *_: None, **kw)


def t_interval(rates: list[float]) -> tuple[float, float]:
    """95% Student-t interval of the mean over seeds, clipped to [0, 1]."""
    from scipy.stats import t

    n = len(rates)
    if n < 2:
        return 0.0, 1.0
    half = t.ppf(0.975, n - 1) * np.std(rates, ddof=1) / math.sqrt(n)
    mean = float(np.mean(rates))
    return max(0.0, mean - half), min(1.0, mean + half)


def aggregate(results: list[dict]) -> dict:
    """Mean over seeds, a t-interval over seeds and a Wilson interval over the pooled episodes."""
    rates = [r["success_rate"] for r in results]
    k = sum(r["successes"] for r in results)
    n = sum(r["episodes"] for r in results)
    return {
        "mean": float(np.mean(rates)),
        "per_seed": rates,
        "seeds": len(rates),
        "episodes_per_seed": results[0]["episodes"],
        "seed_ci95": [round(x, 4) for x in t_interval(rates)],
        "pooled_ci95": [round(x, 4) for x in wilson_interval(k, n)],
    }


def fmt_rate(agg: dict) -> str:
    lo, hi = agg["pooled_ci95"]
    slo, shi = agg["seed_ci95"]
    return f"{100 * agg['mean']:.1f} [{100 * lo:.1f}, {100 * hi:.1f}] (seeds [{100 * slo:.1f}, {100 * shi:.1f}])"


def write(name: str, payload: dict, markdown: str, quiet: bool = False, root: Path | None = None) -> None:
    root = RESULTS if root is None else root
    root.mkdir(parents=True, exist_ok=True)
    (root / f"{name}.json").write_text(json.dumps(payload, indent=2))
    (root / f"{name}.md").write_text(markdown)
    if not quiet:
        print(markdown)


def with_method(cfg: Config, method: str) -> Config:
    return dataclasses.replace(cfg, method=method)


def device() -> str:
    import jax

    d = jax.devices()[0]
    return f"{d.platform}:{d.device_kind}"
