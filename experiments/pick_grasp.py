"""Where a pick run's adapted policy fails: reaching, grasping or lifting the goal box.

    python -m experiments.pick_grasp RUN_DIR [--demos DATASET] [--fold F] [--episodes 40]

Adapts on each task's demos of the fold (default: the run's held-out fold; episode e on task e
mod N, as eval.py does), rolls the mean action out, and reads from the observations, per episode:
how near the grasp centre came to the goal box, the fingers' closure at that moment (``closed
early``: already past the box's width, so they can no longer close on it), how high the goal box
and any box were lifted, and how far the goal box ended from its goal location (at the last
observation, one step before the end; success also needs it held there).  README's pick section quotes it.
"""

from __future__ import annotations

import argparse

import numpy as np

from experiments.common import adapted_episodes
from leafjax.checkpoint import read_config
from tasks import gripper
from tasks.registry import make

LIFTED = 0.01  # m: a box this far above its start counts as lifted


def grasp_stages(family, obs: np.ndarray, goal_box: np.ndarray) -> dict:
    """Per-episode readouts ``[E]`` from observations ``[E, T, obs]`` and each episode's goal box ``[E]``
    (the box's index among the boxes)."""
    e = np.arange(len(goal_box))
    hand = np.asarray(family.effector(obs))  # [E, T, 3]
    boxes = np.asarray(family.obs_objects(obs))[:, :, family.n_doors :]  # [E, T, n_boxes, 3]
    closure = np.asarray(family.obs_closure(obs))  # [E, T]
    reach = np.linalg.norm(boxes[e, :, goal_box] - hand, axis=-1)  # [E, T]
    nearest = reach.argmin(axis=1)
    lift = boxes[..., 2] - boxes[:, :1, :, 2]  # [E, T, n_boxes], from each box's start
    goal_place = boxes[e, 0, goal_box] + np.array([0.0, 0.0, gripper.LIFT])  # the goal location, as box_goal
    return {
        "end_to_goal": np.linalg.norm(boxes[e, -1, goal_box] - goal_place, axis=-1),
        "min_reach": reach.min(axis=1),
        "closure_at_min_reach": closure[e, nearest],
        "closed_early": closure[e, nearest] > gripper.CLOSURE_ON_BOX + gripper.BOX_SQUEEZE[1],
        "goal_lift": lift[e, :, goal_box].max(axis=1),
        "any_lift": lift.max(axis=(1, 2)),
    }


def summary(stages: dict, success: np.ndarray) -> dict:
    return {
        "episodes": int(len(success)),
        "success": float(success.mean()),
        "median_min_reach_cm": round(100 * float(np.median(stages["min_reach"])), 2),
        "within_1cm": float(np.mean(stages["min_reach"] < 0.01)),
        "closed_early": float(stages["closed_early"].mean()),
        "goal_box_lifted": float(np.mean(stages["goal_lift"] > LIFTED)),
        "any_box_lifted": float(np.mean(stages["any_lift"] > LIFTED)),
        "median_goal_lift_cm": round(100 * float(np.median(stages["goal_lift"])), 2),
        "median_end_to_goal_cm": round(100 * float(np.median(stages["end_to_goal"])), 2),
        "ends_within_2cm_of_goal": float(np.mean(stages["end_to_goal"] < gripper.PICK_RADIUS)),
    }


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir")
    p.add_argument("--demos", default=None, help="a dataset folder (default: the run's own)")
    p.add_argument("--fold", type=int, default=None, help="default: the run's held-out fold")
    p.add_argument("--episodes", type=int, default=40)
    args = p.parse_args(argv)

    def measure(learner, theta, task, traj, demos):
        return traj.obs[:, 0], traj.success[0], task.goal_idx

    family = make(read_config(args.run_dir).data.family)
    if getattr(family, "n_doors", 1) or not getattr(family, "n_boxes", 0):
        raise SystemExit(f"{args.run_dir}: a {family.name} run; pick_grasp reads boxes-only (pick) runs")
    obs, success, goal = adapted_episodes(args.run_dir, args.episodes, measure, args.demos, args.fold)
    out = summary(grasp_stages(family, obs, goal), success)
    print(out)
    return out


if __name__ == "__main__":
    main()
