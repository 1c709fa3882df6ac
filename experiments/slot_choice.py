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

import jax.numpy as jnp
import numpy as np

from experiments.common import adapted_episodes
from leafjax import networks
from leafjax.checkpoint import read_config


def slot_choice(run_dir: str, demos_path: str | None, fold_index: int | None, episodes: int):
    """The goal's weight, whether it is the largest, and success, each ``[episodes]``."""
    cfg = read_config(run_dir)
    if cfg.policy != "slots":
        raise SystemExit(f"{run_dir}: a {cfg.policy} policy; this looks at slots-policy runs")

    def measure(learner, theta, task, traj):
        weights = networks.make_slot_weights(cfg.hidden, cfg.mean_init_scale, learner.layout)(theta, traj.obs[-1, 0])
        return weights[task.goal_idx], jnp.argmax(weights) == task.goal_idx, traj.success[0]

    return adapted_episodes(run_dir, episodes, measure, demos_path, fold_index)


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
