"""One meta-iteration split into adaptation, rollout, GAE and the n_meta updates, against plain PPO.

    python -m bench.meta_split [--preset point_nav-biased] [--tasks N] [--envs N] [--n-meta N]

Each piece is the :mod:`leafjax.leaf` function the train step runs (``adapt_tasks``, ``rollout_tasks``,
``meta_batch`` = linear baseline + GAE, ``meta_updates``), jitted on its own and timed on the
same inputs: one warm-up call (compile) excluded, then the median of ``--repeats`` calls with
``block_until_ready``.  "step" is the trainer's whole jitted step (sampling and metrics
included), for comparison with the sum of the pieces.

The baseline is a plain PPO step on the same env with the same task x env count, unroll and
number of updates: the same rollout, GAE and ``n_meta`` PPO updates of the policy itself, with
no inner adaptation (``inner_steps=0``, fixed L2 loss: no alpha, no phi).  brax's
``ppo.train`` is not used: it calls ``jax.device_put_replicated``, which the pinned jax no
longer has (it is also a different PPO: learned value net, minibatches).  Last, raw
``jit(vmap(env.step))`` at the same batch (``bench.rollout_ratio``'s) gives the whole meta-step's
env-steps/s as a share of raw stepping (``against_raw``).  Writes ``bench/results/meta_split.json``.
"""

from __future__ import annotations

import argparse
import dataclasses

import jax

from bench.common import (
    Results,
    add_config_args,
    config_from,
    demo_set,
    device_name,
    env_steps,
    median_seconds,
    print_table,
    time_train_step,
    timed,
)
from bench.rollout_ratio import raw_steps
from leafjax import leaf
from leafjax.meta import Learner
from tasks.registry import make

BASELINE = "plain PPO: rollout + GAE + n_meta PPO updates of theta, no inner adaptation (not brax ppo.train)"
PIECES = ("adapt", "rollout", "gae", "updates")


def measure(name: str, learner: Learner, train_set, repeats: int, results: Results) -> dict:
    """Median seconds of every piece and of the whole step of one learner; each also a row of ``results``."""
    state = learner.init_state(0)
    key_tasks, key_roll = jax.random.split(jax.random.fold_in(state.key, 0))
    cfg = learner.cfg
    tasks, demos, perfect = jax.jit(lambda d, k: leaf.sample_tasks(cfg, d, k))(train_set, key_tasks)
    out = {}

    def run(piece, fn, *args):
        first, out[piece], value = timed(jax.jit(fn), *args, repeats=repeats)
        results.add({"step": name, "piece": piece, "median_s": out[piece], "first_call_s": first})
        print(f"  {name:5} {piece:8} {out[piece] * 1e3:10.2f} ms  (first call, compile included, {first:.1f} s)",
              flush=True)
        return value

    thetas = run("adapt", lambda *a: leaf.adapt_tasks(learner, *a), state.params, demos)
    traj, _ = run("rollout", lambda *a: leaf.rollout_tasks(learner, *a, cfg.envs_per_task), thetas,  # as the step
                  state.params.theta, tasks, key_roll)
    batch = run("gae", leaf.meta_batch, demos, perfect, traj)
    run("updates", lambda *a: leaf.meta_updates(learner, leaf.ppo_loss, *a), state.params, state.opt_state, batch)
    n_steps = env_steps(learner.cfg, learner.family)
    whole = time_train_step(learner, train_set, repeats=repeats)
    out["step"], out["sum"] = whole["step_s"], sum(out[p] for p in PIECES)
    results.add({"step": name, "piece": "step", "median_s": whole["step_s"], "first_call_s": whole["compile_s"],
                 "env_steps": n_steps, "us_per_env_step": 1e6 * whole["step_s"] / n_steps})
    print(f"  {name:5} {'step':8} {whole['step_s'] * 1e3:10.2f} ms  (first call {whole['compile_s']:.1f} s)", flush=True)
    return out


def against_raw(cfg, family, step_s: float, repeats: int) -> dict:
    """The whole meta-step's env-steps/s against raw ``jit(vmap(step))`` (``bench.rollout_ratio``'s, random
    actions through the horizon) at the same batch, tasks x envs."""
    tasks = jax.vmap(family.sample_task)(jax.random.split(jax.random.PRNGKey(0), cfg.tasks_per_batch))
    raw_s = median_seconds(raw_steps(family, tasks, cfg.envs_per_task), jax.random.PRNGKey(2), repeats=repeats)
    n = env_steps(cfg, family)
    return {"meta_step": n / step_s, "raw": n / raw_s, "meta_over_raw": raw_s / step_s}


def plain_ppo(cfg):
    """The same config without the meta parts: no inner steps, fixed L2 loss (no alpha, no phi)."""
    return dataclasses.replace(cfg, method="leaf-l2", inner_steps=0)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_config_args(p)
    p.add_argument("--repeats", type=int, default=5)
    args = p.parse_args(argv)
    cfg = config_from(args)
    family = make(cfg.data.family)
    n_steps = env_steps(cfg, family)
    results = Results("meta_split", args.out, preset=args.preset, config=dataclasses.asdict(cfg), baseline=BASELINE,
                      env_steps_per_iteration=n_steps)
    print(f"device {device_name()}; {args.preset}: {cfg.tasks_per_batch} tasks x {cfg.envs_per_task} envs x "
          f"{family.horizon} steps = {n_steps} env steps, n_meta {cfg.n_meta}, {cfg.inner_steps} inner steps "
          f"({cfg.method})", flush=True)
    train_set = demo_set(cfg, cfg.tasks_per_batch)
    meta = measure("meta", Learner(cfg, family), train_set, args.repeats, results)
    ppo = measure("ppo", Learner(plain_ppo(cfg), family), train_set, args.repeats, results)
    rows = [{"piece": k, "meta_ms": meta[k] * 1e3, "ppo_ms": ppo[k] * 1e3, "ratio": meta[k] / ppo[k]}
            for k in (*PIECES, "sum", "step")]
    rows.append({"piece": "us/env-step", "meta_ms": 1e6 * meta["step"] / n_steps,
                 "ppo_ms": 1e6 * ppo["step"] / n_steps, "ratio": meta["step"] / ppo["step"]})
    print(f"\nbaseline: {BASELINE}\nupdates = {cfg.n_meta} AdamW steps, each re-adapting (second order) for meta")
    print_table(rows, [("piece", "piece", ""), ("meta_ms", "meta ms", ".3f"), ("ppo_ms", "ppo ms", ".3f"),
                       ("ratio", "meta/ppo", ".2f")])
    results.meta["summary"] = rows
    results.meta["against_raw"] = against_raw(cfg, family, meta["step"], args.repeats)
    print("env-steps/s: " + ", ".join(f"{k} {v:.3g}" for k, v in results.meta["against_raw"].items()))
    print("wrote", results.write())


if __name__ == "__main__":
    main()
