"""Which target a slots-policy run's adapted scores choose, and how firmly.

    python -m experiments.slot_choice RUN_DIR [--demos DATASET] [--fold 0] [--episodes 200]

Adapts on each task's demos of the fold (episode e on task e mod N, as eval.py does) and reads the
adapted slot weights at the episode's last observation (the scorer sees only the targets'
positions, so they barely move within an episode).  Prints how often the goal's weight is the
largest, its 10/50/90th percentiles and the success rate of the mean-action rollout when the
choice is right and when it is wrong.  README's Fig. 4 section quotes it for the 10.4 cm demos.
"""

from __future__ import annotations

import argparse

import jax
import jax.numpy as jnp
import numpy as np

from leafjax import networks
from leafjax.checkpoint import read_config
from leafjax.demos import load_fold
from leafjax.evaluate import adapted_theta, eval_dataset, learner_for, restore_params
from leafjax.rollout import rollout


def slot_choice(run_dir: str, demos_path: str | None, fold_index: int | None, episodes: int):
    """The goal's weight, whether it is the largest, and success, each ``[episodes]``."""
    cfg = read_config(run_dir)
    if cfg.policy != "slots":
        raise SystemExit(f"{run_dir}: a {cfg.policy} policy; this looks at slots-policy runs")
    learner = learner_for(cfg)
    params, _ = restore_params(learner, [run_dir], [cfg], log=lambda *_: None)
    params = jax.tree.map(lambda x: x[0], params)
    fold = load_fold(eval_dataset(cfg, learner.family, demos_path),
                     cfg.heldout_fold if fold_index is None else fold_index, learner.family)
    scorer = networks.score_module(cfg.hidden, cfg.mean_init_scale)

    def one(i, key):
        demos, task = jax.tree.map(lambda x: x[i], (fold.demos, fold.task))
        theta = adapted_theta(learner, params, demos, cfg.inner_steps, key)
        traj = rollout(learner.family, learner.policy_mean, theta, task, key, 1, deterministic=True)
        weights = networks.slot_weights(scorer, theta["score"], traj.obs[-1, 0], learner.layout)
        return weights[task.goal_idx], jnp.argmax(weights) == task.goal_idx, traj.success[0]

    idx = jnp.arange(episodes) % fold.n_tasks
    out = jax.jit(jax.vmap(one))(idx, jax.random.split(jax.random.PRNGKey(0), episodes))
    return tuple(np.asarray(x) for x in out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run_dir")
    p.add_argument("--demos", default=None, help="a dataset directory (default: the run's own)")
    p.add_argument("--fold", type=int, default=None, help="default: the run's held-out fold")
    p.add_argument("--episodes", type=int, default=200)
    args = p.parse_args()
    goal_weight, right, success = slot_choice(args.run_dir, args.demos, args.fold, args.episodes)
    print(f"{args.episodes} episodes: success {success.mean():.3f}; the goal's weight is the largest in "
          f"{right.mean():.3f}; its 10/50/90%: {np.percentile(goal_weight, [10, 50, 90]).round(3)}")
    for name, chosen in (("right", right), ("wrong", ~right)):
        if chosen.any():
            print(f"  success when the choice is {name}: {success[chosen].mean():.3f} ({chosen.sum()} episodes)")


if __name__ == "__main__":
    main()
