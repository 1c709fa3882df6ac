"""Shipped or trained cells on tasks that no run trained on and no choice of row was made on.

    python -m experiments.fresh_tasks CELL [CELL ...] [--data-seed 1] [--keep-bias] [--episodes 200] [--out FILE.jsonl]

CELL is a folder of a cell's seed runs (``checkpoints/door-gesture``, or a row's under
``results/runs``). Each cell's runs trained on folds 0-3 of the dataset their config names, and every row was scored on its fold 4. This
records the same config's dataset with another seed (new layouts, goals and demos; once, beside the
others in the run's data dir) and evaluates the cell on its fold 4 with the run's inner steps and with 0
(θ alone), as ``eval.py --demos DATASET --inner-steps K 0`` would. It prints each cell's pooled rate,
as Table 2 pools them, and writes one JSON line per seed and count to ``--out``.

The new seed draws the ``biased`` demos' offset direction anew too, unless ``--keep-bias``: the paper
holds that direction fixed through an experiment, so only with it are the new tasks the run's
experiment's (``DataConfig.bias_seed``; README, Table 2).  Datasets without biased demos (gesture, say)
are the same either way.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from experiments.common import aggregate, fmt_rate, record_dataset
from leafjax.checkpoint import read_config
from leafjax.demos import bias_seed
from leafjax.evaluate import evaluate_runs_at_steps


def fresh_dataset(run_dir: Path, data_seed: int, keep_bias: bool = False) -> Path:
    """The run's dataset config recorded with ``data_seed`` in place of its own seed; ``keep_bias``: the
    biased demos' offset direction still the run's."""
    cfg = read_config(run_dir)
    if cfg.demos:
        raise SystemExit(f"error: {run_dir} trained on given demos ({cfg.demos}): there is no config to record anew")
    if data_seed == cfg.data.seed:
        raise SystemExit(f"error: --data-seed {data_seed} is the seed {run_dir} trained on")
    data = dataclasses.replace(cfg.data, seed=data_seed)
    if keep_bias:
        data = dataclasses.replace(data, bias_seed=bias_seed(cfg.data))
    return record_dataset(dataclasses.replace(cfg, data=data))


def evaluate_cell(cell: Path, data_seed: int, episodes: int, keep_bias: bool = False) -> tuple[list[dict], list[dict]]:
    """The cell's seeds on the fresh dataset's held-out fold: a result per seed with their own inner
    steps, and one with 0."""
    runs = sorted(cell.glob("seed*"))
    if not runs:
        raise SystemExit(f"error: {cell} has no seed* run folders")
    path = fresh_dataset(runs[0], data_seed, keep_bias)
    adapted, alone = evaluate_runs_at_steps(runs, (None, 0), demos_path=path, episodes=episodes,
                                            log=lambda m: print(m, file=sys.stderr))
    return tuple([dict(r, cell=str(cell), data_seed=data_seed, keep_bias=keep_bias) for r in results]
                 for results in (adapted, alone))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m experiments.fresh_tasks", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("cells", nargs="+", type=Path, help="folders of a row's seed runs")
    p.add_argument("--data-seed", type=int, default=1, help="the dataset seed to record anew (default 1)")
    p.add_argument("--keep-bias", action="store_true",
                   help="keep the run's bias direction (new tasks of the same experiment; default: drawn anew)")
    p.add_argument("--episodes", type=int, default=200, help="episodes per seed (episode e on task e mod N)")
    p.add_argument("--out", type=Path, default=None, help="JSON lines, one per seed and count")
    args = p.parse_args(argv)
    lines = []
    for cell in args.cells:
        for results in evaluate_cell(cell, args.data_seed, args.episodes, args.keep_bias):
            lines += results
            counts = ", ".join(str(r["successes"]) for r in results)
            print(f"{cell} inner steps {results[0]['inner_steps']}: {fmt_rate(aggregate(results))} "
                  f"({counts} of {results[0]['episodes']})")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text("".join(json.dumps(r) + "\n" for r in lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
