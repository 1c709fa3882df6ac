"""Rollout throughput inside the train step against raw ``jit(vmap(env.step))``, same batch.

``python -m bench.rollout_ratio --family point_nav --tasks 20 --envs 20``: times, on one device,
(a) raw: ``lax.scan`` over the horizon of ``jit(vmap(env.step))`` with random actions at batch
tasks x envs, and (b) ours: the train step's rollout of the adapted policies (policy forward,
sampling, log-probs) vmapped over tasks at the same batch.  Prints env-steps/s of each and the
ratio ours / raw, and writes ``bench/results/rollout_ratio.json``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import jax
import jax.numpy as jnp

from bench.common import device_name, median_seconds, write_json
from leafjax import demos
from leafjax.config import Config, DataConfig
from leafjax.meta import Learner
from leafjax.presets import PRESETS
from leafjax.rollout import rollout
from tasks import make


def raw_steps(family, tasks, n_envs: int):
    """``[tasks x envs]`` episodes of random actions through jit(vmap(step)) only."""
    n_tasks = jax.tree.leaves(tasks)[0].shape[0]
    flat_tasks = jax.tree.map(lambda x: jnp.repeat(x, n_envs, 0), tasks)
    batch = n_tasks * n_envs

    def run(key):
        key_reset, key_act = jax.random.split(key)
        states = jax.vmap(family.reset_to_task)(jax.random.split(key_reset, batch), flat_tasks)

        def body(s, k):
            a = jax.random.uniform(k, (batch, family.action_size), minval=-1.0, maxval=1.0)
            s = jax.vmap(family.step)(s, a)
            return s, s.reward

        _, r = jax.lax.scan(body, states, jax.random.split(key_act, family.horizon))
        return r.sum()

    return jax.jit(run)


def policy_rollouts(learner, thetas, tasks, n_envs: int):
    fam = learner.family
    roll = lambda th, t, k: rollout(fam, learner.policy_mean, th, t, k, n_envs)
    n_tasks = jax.tree.leaves(tasks)[0].shape[0]
    return jax.jit(lambda key: jax.vmap(roll)(thetas, tasks, jax.random.split(key, n_tasks)).rewards.sum())


def measure(family_name: str, n_tasks: int, n_envs: int, preset: str | None) -> dict:
    cfg = PRESETS[preset][0] if preset else Config(data=DataConfig(family=family_name))
    fam = make(family_name)
    learner = Learner(cfg, fam)
    tasks = jax.vmap(fam.sample_task)(jax.random.split(jax.random.PRNGKey(0), n_tasks))
    data = demos.generate(fam, DataConfig(family=family_name, flaw="perfect", n_tasks=n_tasks, n_demos=4))
    params = learner.init_params(jax.random.PRNGKey(1))
    thetas = jax.jit(jax.vmap(learner.adapt, (None, 0, None)), static_argnums=2)(params, data.demos, cfg.inner_steps)
    key = jax.random.PRNGKey(2)
    steps = n_tasks * n_envs * fam.horizon
    t_raw = median_seconds(raw_steps(fam, tasks, n_envs), key)
    t_ours = median_seconds(policy_rollouts(learner, thetas, tasks, n_envs), key)
    return {"family": family_name, "tasks": n_tasks, "envs_per_task": n_envs, "batch": n_tasks * n_envs,
            "raw_steps_per_s": steps / t_raw, "rollout_steps_per_s": steps / t_ours, "ratio": t_raw / t_ours,
            "policy_hidden": list(cfg.hidden)}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--family", nargs="+", help="families (default: the preset's)")
    p.add_argument("--tasks", type=int, nargs="+", help="tasks per batch (default: the preset's)")
    p.add_argument("--envs", type=int, help="envs per task (default: the preset's)")
    p.add_argument("--preset", default="point_nav-biased", help="policy size (and the defaults above) from this preset")
    p.add_argument("--out", type=Path, help="JSON path (default bench/results/rollout_ratio.json)")
    args = p.parse_args(argv)
    cfg = PRESETS[args.preset][0]
    families, tasks = args.family or [cfg.data.family], args.tasks or [cfg.tasks_per_batch]
    rows = [measure(f, t, args.envs or cfg.envs_per_task, args.preset) for f in families for t in tasks]
    print(f"device {device_name()}")
    print(f"{'family':10} {'batch':>7} {'raw steps/s':>13} {'rollout steps/s':>16} {'ratio':>6}")
    for r in rows:
        print(f"{r['family']:10} {r['batch']:7d} {r['raw_steps_per_s']:13.3g} {r['rollout_steps_per_s']:16.3g} "
              f"{r['ratio']:6.2f}")
    print("wrote", write_json("rollout_ratio", {"rows": rows}, args.out))


if __name__ == "__main__":
    main()
