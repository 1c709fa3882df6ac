"""Named configs: each preset is a Config, not a list of flags.  ``python -m leafjax.presets``."""

from __future__ import annotations

import dataclasses
import sys

from leafjax.config import Config, DataConfig
from leafjax.demos import FLAWS
from leafjax.methods import METHODS, get_method
from leafjax.start import warm_start_config
from tasks.registry import FAMILIES, check_name

# CPU-friendly PPO settings for the 2D families: fewer envs and meta-updates per rollout batch than
# the authors' 40 / 100 (measured to learn point_nav in minutes on 2 cores; see README).
_FAST_2D = dict(hidden=(64, 64), envs_per_task=20, n_meta=20)

# GPU settings for the 3D families (horizon 100): the authors' 4x64 policy, 20 tasks per meta-batch and 40
# episodes per task, 20 meta-updates per rollout batch (not 100) so an iteration stays short.
# - No entropy bonus: under AdamW its constant gradient drove the policy's entropy up in every door LeaF run.
# - The meta lr decays (cosine, to a tenth over the run) rather than stepping down at an iteration: door runs
#   learned by iteration 50-150 and then swung (KL spikes to 0.5-1.0 at a constant rate), and a step at a
#   fixed iteration assumes when a seed starts learning (docs/experiment-log.md).
# - 40 episodes per task (the authors' value) halve the noise of each task's advantages.
_GPU_3D = dict(hidden=(64, 64, 64, 64), tasks_per_batch=20, envs_per_task=40, n_meta=20, iterations=400,
               entropy_coef=0.0, meta_lr_final=0.1)
# The door reward pays progress to 25 cm, past the 20 cm of success: capped at 20 cm, the misses of every
# learned door policy stopped at 18-20 cm, where the reward stopped paying (docs/experiment-log.md).
_DOOR = dict(door_progress_cap=1.25)

_POINT_NAV_PERFECT = Config(data=DataConfig(family="point_nav", flaw="perfect"), method="leaf-metric", iterations=200,
                            policy="slots", inner_min_action=0.1, **_FAST_2D)

PRESETS: dict[str, tuple[Config, str]] = {
    "point_nav-biased": (
        Config(data=DataConfig(family="point_nav", flaw="biased", bias=0.10), method="leaf-metric", iterations=200,
               **_FAST_2D),
        "Table 1, point_nav: LeaF from demos biased by 10 cm",
    ),
    # The slots policy (as reacher's): meta-trained on perfect demos, the MLP copied the demos' end point, so any
    # test-time bias over 2 cm sank it to ~5% (Fig. 4, README); with slots the adapted scores pick the nearer target.
    # The inner loss skips the frames where the demonstrator stands still (82% of them): with a biased demo they
    # point at neither target, and picked the wrong one at 10 cm more often than a coin would (README, Fig. 4)
    "point_nav-perfect": (
        _POINT_NAV_PERFECT,
        "Fig. 4 (and Fig. 5 with the scripted expert): point_nav from perfect demos (every method ~100% in the paper)",
    ),
    # The same with a demonstrator at a third of the scripted expert's pace: in success after a median 24
    # steps (p10 13, p90 37), not 7, nearer the paper's trained expert (about step 21 by its Fig. 5), so that
    # truncation cuts the arrival off about where it did there (`experiments.expert_noise --speed`; README).
    # Set from the arrival times (1/2: median 16; 1/4: 33, and 8% never arrive), before any run on it
    "point_nav-perfect-slow": (
        dataclasses.replace(_POINT_NAV_PERFECT, data=dataclasses.replace(_POINT_NAV_PERFECT.data, expert_speed=1 / 3)),
        "Fig. 5 probe: point_nav from perfect demos of a demonstrator at 1/3 the expert's pace",
    ),
    # The same pace with 10x the expert's gain (30/s): at 1/3 pace it commands its top speed on each axis
    # until the last step's error, which it closes in one 0.1 s step (time-optimal under the per-axis bound).
    # Its approach never slows before the goal, so a truncated demo shows how to head for the goal but not
    # where to stop; the P-controller's approach slows in proportion to the error all the way, which BC
    # copies and extrapolates (README, Fig. 5).  The gain is the one that makes it time-optimal, not tuned
    "point_nav-perfect-slow-direct": (
        dataclasses.replace(_POINT_NAV_PERFECT,
                            data=dataclasses.replace(_POINT_NAV_PERFECT.data, expert_speed=1 / 3, expert_gain=10.0)),
        "Fig. 5: perfect demos of the slow demonstrator made time-optimal (top speed until it is on the goal)",
    ),
    "point_nav-truncated": (
        Config(data=DataConfig(family="point_nav", flaw="truncated", steps_left=10), method="leaf-metric",
               iterations=200, **_FAST_2D),
        "Fig. 5, point_nav: demos with only their first 10 steps",
    ),
    # 40 envs per task (the authors' value), not 20: it nearly doubled reacher's success on a training fold (README).
    # The slots policy: with the MLP, LeaF's adapted arm stopped a random few cm off the goal (28% held out after
    # 600 iterations); with slots it reached 62% after 150 (README). 1500 iterations, not 600: 79% held out, not 70%
    # (training success flat near 0.80 from about 700 on). Then 200 at a tenth of the meta learning rate: training
    # success 0.80 -> 0.86 over the first 100 (seed 0 on training fold 0 0.86 -> 0.92), 0.89 over the next, and
    # still rising over 300 more at that rate (0.92-0.94 over 1900-2000): 2000 in all, then 300 more, fixed before
    # iteration 2001 (held out 87.2 at 2000, about half a point per 100 since 1700): 2300 (README)
    "reacher-biased": (
        Config(data=DataConfig(family="reacher", flaw="biased", bias=0.10), method="leaf-metric", iterations=2300,
               meta_lr_drop_at=1500, meta_lr_drop=0.1, policy="slots", **{**_FAST_2D, "envs_per_task": 40}),
        "Table 1, reacher: LeaF from demos biased by 10 cm",
    ),
    "door-gesture": (
        Config(data=DataConfig(family="door", flaw="gesture"), method="leaf-critic", **_GPU_3D, **_DOOR),
        "Table 2, door: LeaF from demos that hover before the goal door's handle",
    ),
    "door-mixed": (
        Config(data=DataConfig(family="door", flaw="mixed"), method="leaf-critic", **_GPU_3D, **_DOOR),
        "Table 2, door: LeaF (critic) from mixed demos (each perfect/biased/noisy/truncated/gesture)",
    ),
    # Two stages in one run dir: from scratch no pick rollout ever grasped a box, so PPO had nothing to
    # reinforce; 100 iterations of meta-imitation first, then LeaF from its whole procedure, fine-tuned at a
    # thirtieth of the meta lr and a policy std of 0.05 (docs/experiment-log.md, "Pick").
    "pick-gesture": (
        Config(data=DataConfig(family="pick", flaw="gesture"), method="leaf-metric", warm_start=100, meta_lr=3e-4,
               init_log_std=-3.0, **_GPU_3D),
        "Table 2, pick: LeaF from demos that hover 5 cm above the goal box",
    ),
    "mixed-mixed": (
        Config(data=DataConfig(family="mixed", flaw="mixed"), method="leaf-critic", **_GPU_3D, **_DOOR),
        "the mixed scene (3 doors, 3 boxes, six tasks) from mixed demos",
    ),
    "tiny": (
        Config(
            data=DataConfig(family="point_nav", flaw="biased", n_tasks=50),
            iterations=3, hidden=(16, 16), tasks_per_batch=4, envs_per_task=4, n_meta=2, checkpoint_every=2,
            bc_steps=20,
        ),
        "smoke test for CI: a few seconds of everything",
    ),
}

DEFAULT_PRESET = "point_nav-biased"


def get_preset(name: str, iterations: int | None = None) -> Config:
    """The named config; ``iterations`` (when given) shortens it, for smoke tests."""
    check_name("preset", name, PRESETS)
    cfg = PRESETS[name][0]
    return cfg if iterations is None else dataclasses.replace(cfg, iterations=iterations)


def with_method(cfg: Config, method: str) -> Config:
    """A preset's row of another method (a table's baseline): the same data and settings.  A warm-started
    preset's other methods train from scratch, at its first stage's settings, unless they take a warm
    start too (leaf-critic, leaf-metric)."""
    if cfg.warm_start and get_method(method).loss not in ("critic", "metric"):
        cfg = dataclasses.replace(warm_start_config(cfg), iterations=cfg.iterations)
    return dataclasses.replace(cfg, method=method)


def table() -> str:
    width = max(map(len, PRESETS))
    rows = [f"{'preset'.ljust(width)}  {'family':10} {'flaw':10} {'method':12} reproduces"]
    for name, (cfg, what) in PRESETS.items():
        rows.append(f"{name.ljust(width)}  {cfg.data.family:10} {cfg.data.flaw:10} {cfg.method:12} {what}")
    return "\n".join(rows)


def catalogue() -> str:
    """Every name a command takes, one line each: presets (with the paper row each reproduces),
    methods, task families and flaws.  ``train.py --help`` and ``eval.py --help`` end with it."""
    def block(title: str, items: dict[str, str]) -> str:
        width = max(map(len, items))
        return f"{title}:\n" + "\n".join(f"  {name.ljust(width)}  {what}" for name, what in items.items())

    return "\n\n".join([
        "presets (--preset NAME):\n" + "\n".join("  " + row for row in table().splitlines()),
        block("methods (--method NAME)", {m.name: m.description for m in METHODS.values()}),
        block("task families (--data.family NAME)", {name: what for name, (_, what) in FAMILIES.items()}),
        block("flaws (--data.flaw NAME)", FLAWS),
    ])


def main(argv: list[str]) -> int:
    """``python -m leafjax.presets``: prints the catalogue; arguments are bad input (exit status 2 and
    one line on stderr, as :func:`leafjax.cli.run_main` reports it: this module is below the CLI's)."""
    if argv:
        why = f"python -m leafjax.presets takes no arguments (got {' '.join(argv)})"
        print(f"error: {' '.join(why.split())}", file=sys.stderr)
        return 2
    print(catalogue())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
