"""How often a run's adapted policy succeeds when its actions are sampled at a given exploration std.

    python -m experiments.policy_noise RUN_DIR [--std 0.05 0.14 0.2 0.37] [--inner-steps 0 4]
                                       [--episodes 96] [--fold 0] [--demos DATASET]

PPO learns a task's last stage only from rollouts that reach it.  This adapts the run's theta on
each task's demos of the fold (default: training fold 0, not the held-out one: it is a diagnosis
for training), replaces the policy's std by each ``--std`` in turn and samples its actions, as
the train step's rollouts do, then reports the share of episodes that end in success and the mean
return; the mean action's success (std 0) comes first.  Episode e is on task e mod N, as in
eval.py.  With the expert's figures from ``experiments.expert_noise`` this says whether a run
started at a given ``--init-log-std`` sees any success to learn from.  Writes
``results/policy_noise_<name>.json`` and ``.md`` (``--name``; default: the run dir's last three parts, e.g. ``pick_meta-imitation_seed0``).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

from experiments.common import RESULTS, adapted_episodes, write
from leafjax.checkpoint import read_config
from leafjax.errors import ConfigError
from leafjax.evaluate import wilson_interval
from leafjax.runs import require_run_dir


def outcome(learner, theta, task, traj, demos):
    return traj.success[0], traj.rewards[:, 0].sum()


def noise_rows(run_dir, stds, inner_steps, episodes: int, fold: int, demos=None) -> list[dict]:
    """One row per (inner-step count, std): final success rate with its Wilson interval and mean return."""
    rows = []
    for k in inner_steps:
        success, ret = adapted_episodes(run_dir, episodes, outcome, demos, fold, k, action_stds=stds)
        for std, s, r in zip([0.0, *stds], success, ret):
            n = int(s.sum())
            rows.append({"inner_steps": k, "std": std, "episodes": episodes, "successes": n,
                         "success_rate": n / episodes, "ci95": [round(x, 4) for x in wilson_interval(n, episodes)],
                         "mean_return": float(r.mean())})
    return rows


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run_dir")
    p.add_argument("--std", type=float, nargs="+", default=[0.05, 0.14, 0.2, 0.37])
    p.add_argument("--inner-steps", type=int, nargs="+", default=None, help="default: 0 and the run's count")
    p.add_argument("--episodes", type=int, default=96)
    p.add_argument("--fold", type=int, default=0)
    p.add_argument("--demos", default=None, help="dataset to adapt on (default: the run's own)")
    p.add_argument("--name", default=None)
    args = p.parse_args(argv)
    if args.episodes < 1 or any(s <= 0 for s in args.std):
        p.error("--episodes must be >= 1 and every --std > 0 (std 0, the mean action, is always reported)")
    try:
        require_run_dir(args.run_dir)
    except ConfigError as e:
        p.error(str(e))
    cfg = read_config(args.run_dir)
    steps = args.inner_steps if args.inner_steps is not None else [0, cfg.inner_steps]
    name = args.name or "_".join(Path(args.run_dir).resolve().parts[-3:])
    t = time.perf_counter()
    rows = noise_rows(args.run_dir, args.std, steps, args.episodes, args.fold, args.demos)
    lines = [f"{args.run_dir} ({cfg.method}, {cfg.data.family}): adapted on fold {args.fold}, actions sampled "
             f"with each std (log-std in brackets; 0 = the mean action), {args.episodes} episodes each", "",
             "| inner steps | std | final success [95% CI] | mean return |", "|---|---|---|---|"]
    for r in rows:
        log = f" ({math.log(r['std']):.2f})" if r["std"] else ""
        lines.append(f"| {r['inner_steps']} | {r['std']:g}{log} | {r['success_rate']:.3f} "
                     f"[{r['ci95'][0]:.3f}, {r['ci95'][1]:.3f}] | {r['mean_return']:.1f} |")
    print("\n".join(lines))
    print(f"{time.perf_counter() - t:.0f} s")
    write(f"policy_noise_{name}", {"run_dir": str(args.run_dir), "fold": args.fold, "rows": rows},
          "\n".join(lines) + "\n", quiet=True)
    print("wrote", RESULTS / f"policy_noise_{name}.md")


if __name__ == "__main__":
    main()
