"""Where a reacher run's adapted policies end: distance to the goal over time and the final miss.

    python -m experiments.reacher_misses checkpoints/table1/reacher/leaf-metric/seed0 [--episodes 200]

Adapts on each held-out task's demos (episode e on task e mod N, as eval.py does), rolls the mean
action out and prints the goal distance's 10/50/90th percentiles at a few steps, how much it still
changes over the last 10 steps, and the final miss vector (fingertip minus goal) against the
direction of the distractor.  README's reacher section quotes its output for the shipped seed 0.
"""

from __future__ import annotations

import argparse

import jax.numpy as jnp
import numpy as np

from experiments.common import adapted_episodes
from leafjax.checkpoint import read_config

STEPS = (5, 10, 15, 20, 30, 40, 49)


def final_misses(run_dir: str, episodes: int):
    """Goal distance ``[episodes, T]`` (cm), final miss ``[episodes, 2]`` (cm) and goal->distractor ``[episodes, 2]``."""
    family = read_config(run_dir).data.family
    if family != "reacher":
        raise SystemExit(f"{run_dir}: a {family} run; this looks at reacher runs")

    def measure(learner, theta, task, traj, _demos):
        miss = learner.family.effector(traj.obs[:, 0])[:, :2] - task.goal  # fingertip - goal (m), [T, 2]
        return jnp.linalg.norm(miss, axis=-1), miss[-1], task.targets[1 - task.goal_idx] - task.goal

    return [100 * x for x in adapted_episodes(run_dir, episodes, measure)]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run_dir")
    p.add_argument("--episodes", type=int, default=200)
    args = p.parse_args()
    distance, miss, separation = final_misses(args.run_dir, args.episodes)
    print(f"{args.episodes} held-out episodes; distance to the goal before the step's action (cm):")
    for t in STEPS:
        print(f"  step {t:2d}: 10/50/90% {np.percentile(distance[:, t], [10, 50, 90]).round(2)}")
    print(f"within 2 cm at step 49, before its action (eval.py's success is after it): {(distance[:, -1] < 2).mean():.3f}")
    print(f"median |change| over the last 10 steps: {np.median(np.abs(distance[:, -1] - distance[:, -11])):.3f} cm")
    print(f"final miss vector: mean {miss.mean(0).round(2)} cm, std {miss.std(0).round(2)} cm")
    toward = np.sum(miss * separation, 1) / np.linalg.norm(separation, axis=1)
    print(f"miss towards the distractor: mean {toward.mean():.2f} cm, positive in {(toward > 0).mean():.2f}")


if __name__ == "__main__":
    main()
