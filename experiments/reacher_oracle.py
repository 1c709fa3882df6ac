"""Diagnostic only: train.py on reacher with the goal always in slot 0, so the observation says
which target is the goal.  It bounds what the reach itself can learn in a budget; no table uses it.

    python -m experiments.reacher_oracle --preset reacher-biased --policy mlp --iterations 150 --run-dir runs/re_oracle

Its datasets go to ``data/oracle`` (their names hash the config, not the patched tasks, so they must
not share the usual cache).
"""


import jax.numpy as jnp

import train
from leafjax.cli import run_main
from tasks.reacher import Reacher

_sample_task = Reacher.sample_task


def goal_in_slot_0(self, key):
    task = _sample_task(self, key)
    return task.replace(goal_idx=jnp.zeros_like(task.goal_idx))


if __name__ == "__main__":
    Reacher.sample_task = goal_in_slot_0
    run_main(lambda argv: train.main([*argv, "--data-dir", "data/oracle"]))
