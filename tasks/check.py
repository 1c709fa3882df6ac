"""Checks a family's scripted behaviours: ``python -m tasks.check FAMILY --episodes N``.

Rolls out, on freshly sampled tasks, the expert (``perfect``), the ``gesture``, a ``noisy`` expert
(action noise of std ``NOISE_STD`` and a random ``NOISY_OFFSET`` aim offset drawn once per
episode), a ``biased`` one (aim offset of ``BIAS`` in a random direction per episode) and reports
each one's success rate at the end of the episode.  A truncated demo is the expert's trajectory
cut short; it is not a policy of its own, so ``truncated`` reports the expert's success.
The last stdout line is one JSON object:
``{"family": ..., "episodes": N, "success": {"perfect": ..., "gesture": ..., "noisy": ..., ...}}``.
Exit status 2 (with a one-line reason on stderr) on an unknown family.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable

import jax
import jax.numpy as jnp
from brax.envs.base import State
from flax import struct

from tasks.base import Task, TaskFamily
from tasks.registry import FAMILIES, family_arg, make

NOISE_STD = 0.1  # action noise of the noisy expert
NOISY_OFFSET = 0.01  # m: aim offset of the noisy expert (random direction, once per episode)
BIAS = 0.10  # m: aim offset of the biased expert (DESIGN's Table 1 bias)

# policy_fn(state, key) -> action [action_size]; the key is fresh each step.
PolicyFn = Callable[[State, jax.Array], jax.Array]


@struct.dataclass
class Rollout:
    obs: jax.Array  # [T, obs_size] observation before each action
    action: jax.Array  # [T, action_size]
    reward: jax.Array  # [T] reward after each action
    success: jax.Array  # [T] whether the task is achieved after each action

    @property
    def final_success(self) -> jax.Array:
        return self.success[..., -1]


def rollout_policy(family: TaskFamily, task: Task, key: jax.Array, policy_fn: PolicyFn) -> Rollout:
    """One episode of ``task`` over ``family.horizon`` steps (a ``lax.scan``; vmap it for a batch).

    The action is clipped to [-1, 1] before it is recorded, as the env applies it.
    """
    key_reset, key_steps = jax.random.split(key)
    state = family.reset_to_task(key_reset, task)

    def step(state: State, key: jax.Array):
        action = jnp.clip(policy_fn(state, key), -1.0, 1.0)
        next_state = family.step(state, action)
        return next_state, Rollout(
            obs=state.obs, action=action, reward=next_state.reward, success=next_state.metrics["success"]
        )

    _, rollout = jax.lax.scan(step, state, jax.random.split(key_steps, family.horizon))
    return rollout


def reset_and_step(family: TaskFamily) -> Callable:
    """``(keys [B], tasks [B], actions [B, action_size]) -> (reset state, state after one step)``,
    jitted: a family's batched reset and first step, for checks of its observations and rewards."""

    def reset_step(key, task, action):
        state = family.reset_to_task(key, task)
        return state, family.step(state, action)

    return jax.jit(jax.vmap(reset_step))


def random_direction(key: jax.Array, dim: int) -> jax.Array:
    v = jax.random.normal(key, (dim,))
    return v / jnp.linalg.norm(v)


def make_policies(family: TaskFamily) -> dict[str, Callable[[Task, jax.Array], PolicyFn]]:
    """Named behaviours; each maps (task, episode key) to a per-step policy."""
    zero = jnp.zeros((family.goal_dim,))

    def perfect(task, key):
        return lambda state, _: family.expert(state, task, zero)

    def gesture(task, key):
        return lambda state, _: family.gesture(state, task, zero)

    def noisy(task, key):
        offset = NOISY_OFFSET * random_direction(key, family.goal_dim)
        return lambda state, k: (
            family.expert(state, task, offset) + NOISE_STD * jax.random.normal(k, (family.action_size,))
        )

    def biased(task, key):
        offset = BIAS * random_direction(key, family.goal_dim)
        return lambda state, _: family.expert(state, task, offset)

    policies = {"perfect": perfect, "noisy": noisy, "biased": biased}
    if hasattr(family, "gesture"):
        policies["gesture"] = gesture
    return policies


def success_rate(family: TaskFamily, behaviour, key: jax.Array, episodes: int) -> float:
    """Mean final success of ``behaviour`` over ``episodes`` tasks drawn from ``family``."""

    def episode(key):
        key_task, key_policy, key_roll = jax.random.split(key, 3)
        task = family.sample_task(key_task)
        return rollout_policy(family, task, key_roll, behaviour(task, key_policy)).final_success

    success = jax.jit(jax.vmap(episode))(jax.random.split(key, episodes))
    return round(float(jnp.mean(success.astype(jnp.float32))), 4)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("family", type=family_arg, help=f"one of: {', '.join(FAMILIES)}")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.episodes < 1:
        print(f"--episodes must be >= 1, got {args.episodes}", file=sys.stderr)
        return 2
    family = make(args.family)
    success = {}
    for i, (name, behaviour) in enumerate(make_policies(family).items()):
        start = time.perf_counter()
        success[name] = success_rate(family, behaviour, jax.random.PRNGKey(args.seed * 1000 + i), args.episodes)
        print(f"{name:>8}: success {success[name]:.3f} ({time.perf_counter() - start:.0f} s)", file=sys.stderr)
    success["truncated"] = success["perfect"]
    print(json.dumps({"family": args.family, "episodes": args.episodes, "success": success}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
