"""How much exploration noise a family's task tolerates: its scripted expert under Gaussian action noise.

    python -m experiments.expert_noise --family pick [--noise 0 0.1 0.2 0.3 0.4] [--episodes 48] [--seed 0] [--speed 1] [--gain 1]

Each episode samples a task, runs the expert with ``noise * N(0, 1)`` added to every action
component (``leafjax.demos.noisy_action``, as the noisy demos are made; clipped to [-1, 1]), and
records whether it ends in success, whether it succeeds at any step, the first step at which it
does (``horizon + 1`` if never: how soon the expert's demos reach the goal, which is what
truncating them from the end takes away, Fig. 5) and its return.  ``--speed`` scales the expert's
actions before the noise, as a dataset's ``expert_speed`` does (a slower demonstrator), and ``--gain``
its feedback gain, as ``expert_gain`` does (point_nav).  One compile serves every level.  A policy trained with PPO explores with such noise (its
Gaussian's std: ``exp(init_log_std)`` at the start), so a noise level at which even the expert
fails is one at which rollouts show the reward nothing of the task's last stage.  Writes
``results/expert_noise_<family>.json`` and ``.md`` (``_speed<S>``, ``_gain<G>`` added at another speed or gain); README's pick
section quotes it.
"""

from __future__ import annotations

import argparse
import functools
import time

import jax
import jax.numpy as jnp
import numpy as np

from experiments.common import RESULTS, write
from leafjax.demos import demonstrator, noisy_action
from leafjax.errors import DemoError
from tasks.check import rollout_policy
from tasks.registry import FAMILIES, make


@functools.lru_cache
def episodes_fn(family, gain: float = 1.0):
    """``(keys [E], tasks [E], noise, speed) -> (final success [E], success at any step [E], first step in
    success [E], return [E])``, jitted once per family and expert gain: ``noise`` and ``speed`` are traced,
    so every level reuses the compile."""
    expert = demonstrator(family, gain)

    def episode(key, task, noise, speed):
        def policy(state, k):
            return noisy_action(speed * expert(state, task, jnp.zeros((family.goal_dim,))), k, noise)

        r = rollout_policy(family, task, key, policy)
        first = jnp.where(r.success.any(), jnp.argmax(r.success) + 1, family.horizon + 1)
        return r.final_success, r.success.any(), first, r.reward.sum()

    return jax.jit(jax.vmap(episode, in_axes=(0, 0, None, None)))


def noisy_expert_episodes(family, noise: float, episodes: int, seed: int, speed: float = 1.0,
                          gain: float = 1.0) -> dict:
    """Success at the end, success at any step and the mean return of ``episodes`` noisy-expert episodes."""
    key_tasks, key_episodes = jax.random.split(jax.random.PRNGKey(seed))
    tasks = jax.vmap(family.sample_task)(jax.random.split(key_tasks, episodes))
    final, ever, first, ret = episodes_fn(family, gain)(jax.random.split(key_episodes, episodes), tasks, jnp.float32(noise),
                                                  jnp.float32(speed))
    p10, median, p90 = np.percentile(np.asarray(first), [10, 50, 90])
    return {"noise": noise, "episodes": episodes, "final_success": float(final.mean()),
            "ever_success": float(ever.mean()), "first_success_step": {"p10": p10, "median": median, "p90": p90},
            "mean_return": float(ret.mean())}


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--family", choices=sorted(FAMILIES), default="pick")
    p.add_argument("--noise", type=float, nargs="+", default=[0.0, 0.1, 0.2, 0.3, 0.4])
    p.add_argument("--episodes", type=int, default=48)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--speed", type=float, default=1.0, help="scales the expert's actions (a dataset's expert_speed)")
    p.add_argument("--gain", type=float, default=1.0, help="scales the expert's feedback gain (a dataset's expert_gain)")
    args = p.parse_args(argv)
    if args.episodes < 1 or any(n < 0 for n in args.noise) or args.speed <= 0:
        p.error("--episodes must be >= 1, every --noise >= 0 and --speed > 0")
    family = make(args.family)
    try:
        demonstrator(family, args.gain)
    except DemoError as e:
        p.error(str(e))
    changed = [(what, v) for what, v in (("speed", args.speed), ("gain", args.gain)) if v != 1]  # in names and titles
    pace = " at " + ", ".join(f"{what} {v:g}" for what, v in changed) if changed else ""
    rows, lines = [], [
        f"{args.family}: the expert{pace} + noise x N(0, 1) on each "
        f"action component, {args.episodes} episodes each "
        f"(seed {args.seed}, {jax.devices()[0].platform})", "",
        "| noise | final success | success at any step | first step in success, median [p10, p90] | mean return | s |",
        "|---|---|---|---|---|---|"]
    for noise in args.noise:
        t = time.perf_counter()
        row = noisy_expert_episodes(family, noise, args.episodes, args.seed, args.speed, args.gain)
        rows.append(row)
        first = row["first_success_step"]
        lines.append(f"| {noise:g} | {row['final_success']:.3f} | {row['ever_success']:.3f} "
                     f"| {first['median']:g} [{first['p10']:g}, {first['p90']:g}] "
                     f"| {row['mean_return']:.1f} | {time.perf_counter() - t:.0f} |")
        print(lines[-1], flush=True)
    name = f"expert_noise_{args.family}" + "".join(f"_{what}{v:.3g}" for what, v in changed)
    write(name, {"family": args.family, "seed": args.seed, "speed": args.speed, "gain": args.gain, "rows": rows},
          "\n".join(lines) + "\n", quiet=True)
    print("wrote", RESULTS / f"{name}.md")


if __name__ == "__main__":
    main()
