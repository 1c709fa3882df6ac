"""Which target a slots-policy run's adapted scores choose, and how firmly.

    python -m experiments.slot_choice RUN_DIR [--demos DATASET] [--fold 0] [--episodes 200]

Adapts on each task's demos of the fold (episode e on task e mod N, as eval.py does) and reads the
adapted slot weights at the episode's last observation (the scorer sees only the targets'
positions, so they barely move within an episode).  Prints how often the goal's weight is the
largest, its 10/50/90th percentiles and the success rate of the mean-action rollout when the
choice is right and when it is wrong.  README's Fig. 4 section quotes it for the 10.4 cm demos.

Beside it, two rules that read only the demos' end points (where each demo's effector is at its
last valid step, averaged over the task's demos): *nearest end* chooses the target nearest that
point; *bias-corrected* first subtracts the fold's median (end - goal), which for ``biased``
demos (one offset per dataset) estimates the bias.  A procedure that learned to undo the bias
chooses as the second does; one that follows where the demos end, as the first.
"""

from __future__ import annotations

import argparse

import jax
import jax.numpy as jnp
import numpy as np

from experiments.common import adapted_episodes
from leafjax import networks
from leafjax.checkpoint import read_config


def demo_end(family, demos) -> jax.Array:
    """Mean over a task's demos ``[K, T, ...]`` of the effector's plane position at each demo's last valid step."""
    last = jnp.maximum(jnp.sum(demos.mask, axis=-1) - 1, 0)  # [K]
    obs = jnp.take_along_axis(demos.obs, last[:, None, None], axis=1)[:, 0]  # [K, obs]
    return jnp.mean(family.effector(obs)[:, :2], axis=0)


def nearest_target(points: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Index of the target nearest each point: points ``[E, 2]``, targets ``[E, n, 2]`` -> ``[E]``."""
    return np.argmin(np.linalg.norm(targets - points[:, None], axis=-1), axis=-1)


def goal_positions(targets: np.ndarray, goal_idx: np.ndarray) -> np.ndarray:
    """Each episode's goal ``[E, 2]``: targets ``[E, n, 2]``, goal_idx ``[E]``."""
    return targets[np.arange(len(goal_idx)), goal_idx]


def goal_separation(targets: np.ndarray, goal_idx: np.ndarray) -> np.ndarray:
    """Distance from the goal to the nearest other target, ``[E]``: targets ``[E, n, 2]``."""
    d = np.linalg.norm(targets - goal_positions(targets, goal_idx)[:, None], axis=-1)
    d[np.arange(len(goal_idx)), goal_idx] = np.inf
    return d.min(axis=-1)


def end_rules(ends: np.ndarray, targets: np.ndarray, goal_idx: np.ndarray) -> dict:
    """Whether the nearest-end and the bias-corrected rule (module docstring) choose the goal, ``[E]`` each."""
    bias = np.median(ends - goal_positions(targets, goal_idx), axis=0)
    return {"nearest end": nearest_target(ends, targets) == goal_idx,
            "bias-corrected": nearest_target(ends - bias, targets) == goal_idx}


def slot_choice(run_dir: str, demos_path: str | None, fold_index: int | None, episodes: int):
    """The goal's weight, whether it is the largest, success, each ``[episodes]``, and the
    demos' end points ``[episodes, 2]``, the targets ``[episodes, n, 2]`` and the goal's index."""
    cfg = read_config(run_dir)
    if cfg.policy != "slots":
        raise SystemExit(f"{run_dir}: a {cfg.policy} policy; this looks at slots-policy runs")

    def measure(learner, theta, task, traj, demos):
        weights = networks.make_slot_weights(cfg.hidden, cfg.mean_init_scale, learner.layout)(theta, traj.obs[-1, 0])
        return (weights[task.goal_idx], jnp.argmax(weights) == task.goal_idx, traj.success[0],
                demo_end(learner.family, demos), task.targets[:, :2], task.goal_idx)

    return adapted_episodes(run_dir, episodes, measure, demos_path, fold_index)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run_dir")
    p.add_argument("--demos", default=None, help="a dataset directory (default: the run's own)")
    p.add_argument("--fold", type=int, default=None, help="default: the run's held-out fold")
    p.add_argument("--episodes", type=int, default=200)
    args = p.parse_args()
    goal_weight, right, success, ends, targets, goal_idx = slot_choice(args.run_dir, args.demos, args.fold,
                                                                       args.episodes)
    print(f"{args.episodes} episodes: success {success.mean():.3f}; the goal's weight is the largest in "
          f"{right.mean():.3f}; its 10/50/90%: {np.percentile(goal_weight, [10, 50, 90]).round(3)}")
    separation = goal_separation(targets, goal_idx)
    print(f"  median goal-to-other-target distance over the episodes: {100 * np.median(separation):.1f} cm")
    for name, chosen in (("right", right), ("wrong", ~right)):
        if chosen.any():
            print(f"  success when the choice is {name}: {success[chosen].mean():.3f} ({chosen.sum()} episodes; "
                  f"median goal-to-other-target distance {100 * np.median(separation[chosen]):.1f} cm)")
    for name, rule in end_rules(ends, targets, goal_idx).items():
        print(f"  the {name} rule chooses the goal in {rule.mean():.3f}; the adapted scores are right or wrong with it in "
              f"{np.mean(rule == right):.3f}")


if __name__ == "__main__":
    main()
