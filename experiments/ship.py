"""Copies trained runs into a small folder that ships with the repo, for ``eval.py`` to re-check.

    python -m experiments.ship results/runs/table2/door/leaf-critic checkpoints/table2/door/leaf-critic

Each ``seed*`` run dir of the source becomes one of the destination with its config.json,
metrics.csv, learning curve and only the checkpoint that ``eval.py`` would use (the newest usable
one), so the copy evaluates exactly like the original.  A cell's ``train.json`` (which seeds trained
together, on which devices) is copied too, so the copy can be resumed in the same seed groups.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from experiments.table import TRAIN_RECORD
from leafjax import checkpoint, plots
from leafjax.evaluate import learner_for
from leafjax.runs import latest_state


def ship_run(src: Path, dest: Path) -> int:
    """Copies run ``src`` into ``dest`` (replaced); returns the iteration of the checkpoint shipped."""
    cfg = checkpoint.read_config(src)
    _, step = latest_state(learner_for(cfg), src, cfg)
    if dest.exists():
        shutil.rmtree(dest)
    (dest / "checkpoints").mkdir(parents=True)
    for name in ("config.json", "metrics.csv"):
        if (src / name).exists():
            shutil.copy2(src / name, dest / name)
    shutil.copytree(src / "checkpoints" / str(step), dest / "checkpoints" / str(step))
    if (dest / "metrics.csv").exists():
        plots.learning_curve(dest)
    return step


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("src", type=Path, help="a folder of seed* run dirs (a table's cell), or one run dir")
    p.add_argument("dest", type=Path)
    args = p.parse_args(argv)
    runs = sorted(args.src.glob("seed*")) or [args.src]
    for run in runs:
        dest = args.dest / run.name if run != args.src else args.dest
        print(f"{run} -> {dest} (iteration {ship_run(run, dest)})")
    if (args.src / TRAIN_RECORD).exists():
        shutil.copy2(args.src / TRAIN_RECORD, args.dest / TRAIN_RECORD)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
