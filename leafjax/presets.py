"""Named configs: each preset is a Config, not a list of flags.  ``python -m leafjax.presets``."""

from __future__ import annotations

import dataclasses
import sys

from leafjax.config import Config, DataConfig
from leafjax.demos import FLAWS
from leafjax.methods import METHODS
from leafjax.start import takes_warm_start, warm_start_config
from tasks.registry import FAMILIES, check_name

# Why each setting is what it is: one line here, the findings in docs/experiment-log.md.

# 2D families on a CPU: fewer envs and meta-updates per rollout batch than the authors' 40 / 100, to learn in minutes.
_FAST_2D = dict(hidden=(64, 64), envs_per_task=20, n_meta=20)

# 3D families on a GPU: the authors' 4x64 policy, 20 tasks per meta-batch and 40 episodes per task;
# 20 meta-updates per rollout batch (not 100) so an iteration stays short;
# no entropy bonus (under AdamW it drove the policy's entropy up);
# the meta lr decays on a cosine to a tenth over the run (a step down at a fixed iteration assumes when a seed learns).
# The door families' reward settings are their own (tasks.gripper.GripperConfig).
_GPU_3D = dict(hidden=(64, 64, 64, 64), tasks_per_batch=20, envs_per_task=40, n_meta=20, iterations=400,
               entropy_coef=0.0, meta_lr_final=0.1)

# The slots policy, so that adaptation picks a target; the inner loss skips the frames where the demonstrator stands still.
_POINT_NAV_PERFECT = Config(data=DataConfig(family="point_nav", flaw="perfect"), method="leaf-metric", iterations=200,
                            policy="slots", inner_min_action=0.1, **_FAST_2D)

PRESETS: dict[str, tuple[Config, str]] = {
    "point_nav-biased": (
        Config(data=DataConfig(family="point_nav", flaw="biased", bias=0.10), method="leaf-metric", iterations=200,
               **_FAST_2D),
        "Table 1, point_nav: LeaF from demos biased by 10 cm",
    ),
    "point_nav-perfect": (
        _POINT_NAV_PERFECT,
        "Fig. 4 (and Fig. 5 with the scripted expert): point_nav from perfect demos (every method ~100% in the paper)",
    ),
    # A demonstrator at a third of the scripted expert's pace, set from its arrival times before any run on it.
    "point_nav-perfect-slow": (
        dataclasses.replace(_POINT_NAV_PERFECT, data=dataclasses.replace(_POINT_NAV_PERFECT.data, expert_speed=1 / 3)),
        "Fig. 5 probe: point_nav from perfect demos of a demonstrator at 1/3 the expert's pace",
    ),
    # 10x the expert's gain: the gain at which the 1/3-pace demonstrator is time-optimal, not tuned.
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
    # 40 envs per task and the slots policy; 2300 iterations, the meta lr a tenth from 1500, once training success had plateaued.
    "reacher-biased": (
        Config(data=DataConfig(family="reacher", flaw="biased", bias=0.10), method="leaf-metric", iterations=2300,
               meta_lr_scales=((1500, 0.1),), policy="slots", **{**_FAST_2D, "envs_per_task": 40}),
        "Table 1, reacher: LeaF from demos biased by 10 cm",
    ),
    "door-gesture": (
        Config(data=DataConfig(family="door", flaw="gesture"), method="leaf-critic", **_GPU_3D),
        "Table 2, door: LeaF from demos that hover before the goal door's handle",
    ),
    "door-mixed": (
        Config(data=DataConfig(family="door", flaw="mixed"), method="leaf-critic", **_GPU_3D),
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
        Config(data=DataConfig(family="mixed", flaw="mixed"), method="leaf-critic", **_GPU_3D),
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
    if cfg.warm_start and not takes_warm_start(method):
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
