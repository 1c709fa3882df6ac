"""Why a door run's adapted policies fail: the wrong door, or the right handle not opened far enough.

    python -m experiments.door_misses checkpoints/door-gesture/seed100 [--episodes 200] [--fold K] [--demos DIR]

Adapts on each held-out task's demos (or fold K's, a validation fold's say; episode e on task e mod
N, as eval.py deals them; ``--demos``: the fold of another dataset of the run's config, new tasks
say), rolls the mean action out and sorts each episode into one outcome (``OUTCOMES``) by the
handles' largest displacement from their closed places over the episode and the handle the grasp
centre came nearest to.  Prints the counts, and for the successes and the failures the goal
handle's largest displacement against the task's 20 cm.  Its output for the earlier door rows
(results/door_misses.txt) is in git history.
"""

from __future__ import annotations

import argparse

import jax.numpy as jnp
import numpy as np

from experiments.common import adapted_episodes
from leafjax.checkpoint import read_config
from tasks.gripper import DOOR_SUCCESS

MOVED = 0.02  # m: a handle displaced this far from its closed place was pulled on, not brushed past
LAST = 11  # the goal handle's displacement over the episode's last 10 steps says whether it still moved

OUTCOMES = (
    "success",  # the goal door open at the episode's end (the task's success, as eval.py counts it)
    "another door opened",  # another handle moved >= 20 cm, the goal's did not
    "goal pulled, short",  # the goal handle moved 2-20 cm at most
    "goal reached, not pulled",  # nearest to the goal handle, which moved < 2 cm
    "another handle reached",  # nearest to another handle; no handle moved >= 20 cm
)


def outcome(success: bool, goal_moved: float, other_moved: float, nearest_is_goal: bool) -> str:
    """One episode's entry of ``OUTCOMES`` from its largest handle displacements (m) and nearest handle."""
    if success:
        return OUTCOMES[0]
    if other_moved >= DOOR_SUCCESS and goal_moved < DOOR_SUCCESS:
        return OUTCOMES[1]
    if goal_moved >= MOVED:
        return OUTCOMES[2]
    return OUTCOMES[3] if nearest_is_goal else OUTCOMES[4]


def door_episodes(run_dir: str, episodes: int, fold=None, demos=None):
    """Per episode: success, the goal's and the others' largest handle displacement (m), whether the handle
    nearest the grasp centre's closest approach was the goal's, and the goal handle's displacement over
    the last 10 steps (m; observations are before each step's action, so the last action is not in it)."""
    cfg = read_config(run_dir)
    if cfg.data.family != "door":
        raise SystemExit(f"{run_dir}: a {cfg.data.family} run; this looks at door runs")

    def measure(learner, theta, task, traj, _demos):
        fam = learner.family
        obs = traj.obs[:, 0]  # [T, obs]
        handles = fam.obs_objects(obs)[:, : fam.n_doors]  # [T, n_doors, 3]
        shift = jnp.linalg.norm(handles - fam.handle_closed(task), axis=-1)  # [T, n_doors]
        moved = shift.max(0)  # [n_doors]
        gap = jnp.linalg.norm(handles - fam.effector(obs)[:, None], axis=-1).min(0)  # closest approach [n_doors]
        is_goal = jnp.arange(fam.n_doors) == task.goal_idx
        return (traj.success[0], moved[task.goal_idx], jnp.where(is_goal, 0.0, moved).max(),
                jnp.argmin(gap) == task.goal_idx, shift[-1, task.goal_idx] - shift[-LAST, task.goal_idx])

    return adapted_episodes(run_dir, episodes, measure, demos_path=demos, fold=fold)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run_dir")
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--fold", type=int, default=None, help="the fold whose tasks to adapt on (default: the run's held-out)")
    p.add_argument("--demos", default=None, help="a dataset dir of the run's config to take the fold from (default: the run's own)")
    args = p.parse_args()
    success, goal_moved, other_moved, nearest_goal, late = door_episodes(args.run_dir, args.episodes, args.fold, args.demos)
    kinds = [outcome(*e) for e in zip(success, goal_moved, other_moved, nearest_goal)]
    where = ("held-out" if args.fold is None else f"fold {args.fold}") + (f" of {args.demos}" if args.demos else "")
    print(f"{args.run_dir}: {args.episodes} {where} episodes, mean action")
    for k in OUTCOMES:
        print(f"  {k:26s} {kinds.count(k):4d}")
    print(f"  the goal handle's largest displacement (success: {100 * DOOR_SUCCESS:.0f} cm) and its change over the"
          " last 10 steps, 10/50/90%:")
    for name, which in (("successes", success.astype(bool)), ("failures", ~success.astype(bool))):
        if which.any():
            print(f"  {name:9s} {np.percentile(100 * goal_moved[which], [10, 50, 90]).round(1)} cm,"
                  f" last 10 steps {np.percentile(100 * late[which], [10, 50, 90]).round(2)} cm")


if __name__ == "__main__":
    main()
