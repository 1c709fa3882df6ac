"""Record point_nav demonstrations with a controller of your own, one .npz file per episode.

``python examples/own_controller.py OUT_DIR [--tasks 250] [--demos 4] [--bias -0.0768 -0.0640] [--speed 1]``

This stands in for demonstrations recorded outside leafjax: the controller below is written here
and uses nothing of the project's scripted expert or its demo recorder.  It drives the point in a
straight line at a constant ``--speed`` (a fraction of full speed) towards where it *thinks* the
goal is, braking linearly inside 5 cm, and it aims ``--bias`` metres off the goal (its own flaw;
the default is 10 cm in the direction of the ``point_nav-biased`` preset's dataset, data seed 0, which
the shipped ``checkpoints/point_nav-biased`` runs were trained on).

Each episode file holds what ``python -m leafjax.convert`` reads (see docs/demos.md):
``obs`` [50, 12] float32, ``actions`` [50, 2] float32, ``task.targets`` [2, 2] float32 and
``task.goal_idx`` [] int32.  Episodes of one task share the task fields, which is how the
converter groups them.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from tasks.point_nav import PointNav

BRAKE_RADIUS = 0.05  # m: speed falls linearly to 0 inside it


def controller(position: jax.Array, aim: jax.Array, cruise: float) -> jax.Array:
    """A constant-speed, straight-line controller: the commanded action in [-1, 1]^2."""
    error = aim - position
    distance = jnp.linalg.norm(error) + 1e-9
    speed = cruise * jnp.minimum(1.0, distance / BRAKE_RADIUS)
    return speed * error / distance


def episode(env: PointNav, task, key: jax.Array, bias: jax.Array, cruise: float):
    """One episode of the biased controller: observations [T, obs] and actions [T, act]."""

    def body(state, _):
        action = controller(state.pipeline_state.qpos, task.goal + bias, cruise)
        return env.step(state, action), (state.obs, action)

    _, (obs, actions) = jax.lax.scan(body, env.reset_to_task(key, task), None, length=env.horizon)
    return obs, actions


def record(out: Path, n_tasks: int, n_demos: int, bias, cruise: float, seed: int) -> int:
    env = PointNav()
    key_tasks, key_starts = jax.random.split(jax.random.PRNGKey(seed))
    tasks = jax.vmap(env.sample_task)(jax.random.split(key_tasks, n_tasks))
    starts = jax.random.split(key_starts, (n_tasks, n_demos))
    run = jax.jit(jax.vmap(jax.vmap(lambda t, k: episode(env, t, k, jnp.asarray(bias), cruise), (None, 0))))
    obs, actions = jax.device_get(run(tasks, starts))
    out.mkdir(parents=True, exist_ok=True)
    for i in range(n_tasks):
        for j in range(n_demos):
            np.savez(out / f"task{i:04d}_demo{j}.npz", obs=obs[i, j].astype(np.float32),
                     actions=actions[i, j].astype(np.float32), **{"task.targets": np.asarray(tasks.targets[i]),
                                                                  "task.goal_idx": np.asarray(tasks.goal_idx[i])})
    return n_tasks * n_demos


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", type=Path, help="folder for the episode files (created)")
    p.add_argument("--tasks", type=int, default=250)
    p.add_argument("--demos", type=int, default=4, help="episodes per task, each from its own start")
    p.add_argument("--bias", type=float, nargs=2, default=[-0.0768, -0.0640], help="aim offset (m)")
    p.add_argument("--speed", type=float, default=1.0, help="cruise speed, a fraction of full speed")
    p.add_argument("--seed", type=int, default=123)
    args = p.parse_args()
    n = record(args.out, args.tasks, args.demos, args.bias, args.speed, args.seed)
    print(f"wrote {n} episodes to {args.out}")


if __name__ == "__main__":
    main()
