"""LeaF on a MuJoCo Playground task: dm_control's ReacherHard (its model ships inside the package).

    python -m examples.playground_reacher --stage train --seeds 0 1 2     # meta-train 3 seeds (one vmapped run)
    python -m examples.playground_reacher --stage eval --seeds 0 1 2      # held-out success, and the control
    python train.py --preset tiny --data.family examples.playground_reacher:reacher_hard --run-dir runs/x

The family (``reacher_hard``, a ``tasks.playground.PlaygroundFamily``): the suite's two-link torque-driven
arm (links of 12 cm, as our own ``reacher``'s) and its small target (1.5 cm, plus the 1 cm finger: the
env's own "within" radius, 2.5 cm).

- Task: the target's planar position, drawn as the suite's own ``reset`` draws it (angle uniform in
  [0, 2 pi), radius uniform in [5, 20] cm); ``place_task`` puts the target's mocap body there.
- Observation (8): cos/sin of both joints, their velocities (in units of ``VEL_SCALE``) and the fingertip's
  position (in units of ``REACH``). The suite's own observation has the finger->target delta: left out, so
  only the demonstrations say where the target is.
- Reward: minus the fingertip-target distance (m), as our reacher's; the suite's reward is 1 inside the
  radius and 0 elsewhere, which gives PPO nothing to climb from a miss.
- Success: the fingertip within the env's radius (2.5 cm) at the end of the episode (the trainer and
  eval.py test the final state), our reacher family's convention.
- Expert: analytic IK (``tasks.reacher.inverse_kinematics``: the same link lengths) to the joint angles
  that put the fingertip at target + aim offset, then PD on the joint torques.

``CONFIG`` below is the proposed GPU run: the one place its settings are written (docs/playground.md).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import jax
import jax.numpy as jnp
from flax import struct
from mujoco_playground import dm_control_suite

from experiments import seeds
from experiments.cells import train_recorded
from experiments.common import RESULTS
from leafjax import progress
from leafjax.config import Config, DataConfig
from tasks.playground import PlaygroundFamily
from tasks.reacher import LINK_LENGTH, inverse_kinematics, wrap_angle

REACH = 2 * LINK_LENGTH  # the suite's arm: shoulder->wrist 0.12 m, wrist->finger 0.12 m
TARGET_RADII = (0.05, 0.20)  # m: the suite's reset draws the target's radius uniform in this range
VEL_SCALE = 10.0  # rad/s: joint velocities are observed in these units
HORIZON = 50  # steps of CTRL_DT: 2 s
CTRL_DT = 0.04  # s: 8 of the suite's 5 ms physics steps per action (its own default is 0.02 s)
# The expert's PD gains per joint (shoulder, wrist), in action units (the motors' gear: 0.05 N m per unit) per rad
# of joint error and per rad/s of joint velocity.  Torque control at 0.04 s: the derivative gain times the step over
# the joint's inertia (wrist about 2.3e-4 kg m^2) must stay well under 2, or the PD loop rings; with 0.5 at both
# joints it did (a 2-4 cm limit cycle, a third of the tasks in).  These settle by step ~20 (docs/playground.md).
EXPERT_KP, EXPERT_KD = (1.5, 0.8), (0.15, 0.07)
NAME = "playground_reacher"  # its cell's name in results (experiments.seeds.BAR holds its bar, 0.90)

# The proposed run (docs/playground.md): reacher-biased's dataset and method (a 10 cm bias; the arm and the
# target annulus are our reacher's size, so the offset is the same fraction of the reach) and its PPO
# settings, with the MLP policy: the slots policy needs an observation that lists targets, and this one has none.
CONFIG = Config(
    data=DataConfig(family="examples.playground_reacher:reacher_hard", flaw="biased", bias=0.10),
    method="leaf-metric", policy="mlp", hidden=(64, 64), iterations=2000, tasks_per_batch=20, envs_per_task=40,
    n_meta=20, meta_lr_scales=((1500, 0.1),),
)


@struct.dataclass
class TargetTask:
    target: jax.Array  # [2] the target's planar position (m)

    @property
    def goal(self) -> jax.Array:
        return self.target


def sample_task(key: jax.Array) -> TargetTask:
    """The target as ReacherHard's ``reset`` draws it."""
    key_angle, key_radius = jax.random.split(key)
    angle = jax.random.uniform(key_angle, ()) * 2 * jnp.pi
    radius = jax.random.uniform(key_radius, (), minval=TARGET_RADII[0], maxval=TARGET_RADII[1])
    return TargetTask(target=radius * jnp.array([jnp.sin(angle), jnp.cos(angle)]))


def place_task(env, data, task: TargetTask):
    mocap = data.mocap_pos.at[env._target_mocap_body_id, :2].set(task.target)
    return data.replace(mocap_pos=mocap)


def fingertip(env, data) -> jax.Array:
    """The fingertip's planar position ``[2]`` (m)."""
    return data.geom_xpos[env._finger_geom_id, :2]


def target_distance(env, data, task: TargetTask) -> jax.Array:
    return jnp.linalg.norm(fingertip(env, data) - task.target)


def success(env, data, task: TargetTask) -> jax.Array:
    return target_distance(env, data, task) <= env._radii  # the suite's "within": target + finger radius


def reward(env, data, action, task: TargetTask) -> jax.Array:
    return -target_distance(env, data, task)


def observe(env, data, task: TargetTask) -> jax.Array:
    """``[8]``: cos/sin of the joints, their velocities, the fingertip; never the target."""
    return jnp.concatenate([jnp.cos(data.qpos), jnp.sin(data.qpos), data.qvel / VEL_SCALE,
                            fingertip(env, data) / REACH])


def expert(env, state, task: TargetTask, aim_offset: jax.Array) -> jax.Array:
    """PD on the torques toward the IK angles of ``target + aim_offset``.

    The shoulder turns freely, so its error is wrapped (the short way round); the wrist stops at +-160 deg,
    so its target is clipped into that range and its error is not wrapped (wrapping would push it into the stop).
    """
    data = state.pipeline_state
    q, qvel = data.qpos, data.qvel
    goal = inverse_kinematics(task.target + aim_offset, q)
    wrist_limit = env._wrist_upper
    error = jnp.stack([wrap_angle(goal[0] - q[0]), jnp.clip(goal[1], -wrist_limit, wrist_limit) - q[1]])
    return jnp.clip(jnp.array(EXPERT_KP) * error - jnp.array(EXPERT_KD) * qvel, -1.0, 1.0)


def reacher_hard(horizon: int = HORIZON) -> PlaygroundFamily:
    """ReacherHard as a leafjax family (``--data.family examples.playground_reacher:reacher_hard``)."""
    env = dm_control_suite.load("ReacherHard", config_overrides={"impl": "jax", "ctrl_dt": CTRL_DT})
    name = "playground_reacher_hard" + ("" if horizon == HORIZON else f"_h{horizon}")  # names its datasets
    return PlaygroundFamily(env, name=name, horizon=horizon, goal_dim=2, sample_task=sample_task, place_task=place_task,
                            success=success, expert=expert, observe=observe, reward=reward)


def reacher_hard_smoke() -> PlaygroundFamily:
    """The same with 5-step episodes, for the CPU test (``tests/test_playground.py``)."""
    return reacher_hard(horizon=5)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m examples.playground_reacher", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--stage", choices=["train", "eval"], required=True)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--iterations", type=int, default=None, help="shorten CONFIG's run (smoke tests, timing)")
    p.add_argument("--runs", type=Path, default=RESULTS / "runs" / "playground_reacher", help="where the run dirs go")
    p.add_argument("--out", type=Path, default=RESULTS / "playground_reacher.json")
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    progress.set_quiet(args.quiet)
    cfg = CONFIG if args.iterations is None else dataclasses.replace(CONFIG, iterations=args.iterations)
    if args.stage == "train":
        train_recorded(cfg, args.seeds, args.runs, quiet=args.quiet)
        return 0
    result = seeds.evaluate(NAME, [args.runs / f"seed{s}" for s in args.seeds], cfg, args.episodes, args.runs)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: result[k] for k in ("summary", "control_summary", "passes", "train_wall_s")}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
