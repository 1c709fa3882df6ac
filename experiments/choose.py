"""Choose between settings on a validation fold, never on the held-out one.

``python -m experiments.choose NAME [--fold 0] [--seeds 0 1 2] [--episodes 200] [--stage all|train|eval]
[--quiet] -- TRAIN_FLAGS`` trains ``TRAIN_FLAGS`` (train.py's: ``--preset reacher-biased --data.n-tasks
4000``) with ``--validation-fold FOLD`` under each seed (one vmapped run, in
``results/runs/choose/NAME``), evaluates each seed on fold FOLD, writes ``results/choose/NAME.json`` and
redraws ``results/choose/README.md``: every candidate measured so far, one line each, for the choice.
The candidates' runs train on the folds but the held-out and the validation one, so their figures say
which setting to take, not what the chosen one scores: train it on all four folds (Table 1's row, say)
and evaluate its held-out fold once.  ``--stage train`` trains only (on the GPU, say) and ``--stage
eval`` evaluates only (on a CPU, from the run dirs brought back); the stages compare the run's config
with TRAIN_FLAGS', so a candidate's name stands for one setting.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from experiments.cells import read_train_record, train_recorded, train_wall
from experiments.common import RESULTS, aggregate, device, evaluate_seeds, fmt_rate, seed_dirs
from leafjax import progress
from leafjax.cli import BadInput, parse_with_preset, run_main
from leafjax.config import to_dict
from leafjax.runs import run_config_changes
from leafjax.trainer import train_folds

ROOT = RESULTS / "choose"
RUNS = RESULTS / "runs" / "choose"


def candidate_config(train_flags: list[str], fold: int):
    """The config of ``train_flags`` (train.py's flags) with ``fold`` kept out of training."""
    _, cfg = parse_with_preset(train_flags, "experiments.choose", lambda p: None)
    cfg = dataclasses.replace(cfg, validation_fold=fold)
    train_folds(cfg)  # a validation fold that is the held-out one (or no fold) fails here
    return cfg


def check_runs(dirs: list[Path], cfg) -> None:
    """Refuses run dirs of another setting than ``cfg`` (their seeds aside): a name is one candidate."""
    for d in dirs:
        diff = run_config_changes(d, cfg, ignore=("seed", "iterations"))
        if diff:
            raise BadInput(f"{d} holds a run of another setting ({', '.join(diff)}); choose another NAME")


def summary_lines(results: list[dict]) -> list[str]:
    lines = ["# Candidates on their validation folds", "",
             "Each trained on the folds but the held-out one and its validation fold; success on the validation "
             "fold, mean over seeds [95% Wilson interval of the pooled episodes]. For choosing a setting only: "
             "the chosen one is then trained on all four folds and its held-out fold evaluated once.", "",
             "| candidate | train flags | fold | seeds | per seed | validation success | train wall (s) | device |",
             "|---|---|---|---|---|---|---|---|"]
    for r in sorted(results, key=lambda r: r["name"]):
        per_seed = " / ".join(f"{v:.3f}" for v in r["per_seed"])
        lines.append(f"| {r['name']} | `{' '.join(r['train_flags'])}` | {r['fold']} | {r['seed_list']} | {per_seed} | "
                     f"{fmt_rate(r)} | {r['train_wall_s']} | {r['device']} |")
    return lines


def write_summary(root: Path | None = None) -> None:
    root = ROOT if root is None else root
    results = [json.loads(p.read_text()) for p in sorted(root.glob("*.json"))]
    (root / "README.md").write_text("\n".join(summary_lines(results)) + "\n")


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="experiments.choose", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("name", help="the candidate's name (its run dirs and result file)")
    p.add_argument("--fold", type=int, default=0, help="the validation fold (never the held-out one)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--stage", choices=["all", "train", "eval"], default="all")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    ours, flags = (argv[:argv.index("--")], argv[argv.index("--") + 1:]) if "--" in argv else (argv, [])
    args = p.parse_args(ours)
    if not flags:
        raise BadInput("give the candidate's train.py flags after --, e.g. -- --preset reacher-biased")
    progress.set_quiet(args.quiet)
    cfg = candidate_config(flags, args.fold)
    root = RUNS / args.name
    dirs = seed_dirs(root, args.seeds)
    check_runs(dirs, cfg)
    if args.stage in ("all", "train"):
        train_recorded(cfg, args.seeds, root, quiet=args.quiet)
        print(f"{args.name}: trained seeds {args.seeds} on {device()}")
    if args.stage == "train":
        return 0
    record = read_train_record(root)
    if record is None or not set(args.seeds) <= set(record["seeds"]):
        raise BadInput(f"{root}: seeds {args.seeds} not trained (run --stage train first)")
    agg = aggregate(evaluate_seeds(dirs, args.episodes, fold=args.fold))
    result = {"name": args.name, "train_flags": flags, "fold": args.fold, "seed_list": args.seeds,
              "config": to_dict(dataclasses.replace(cfg, seed=0)), "train_wall_s": train_wall(root, record),
              "device": " + ".join(record["devices"]), "eval_device": device(), **agg}
    ROOT.mkdir(parents=True, exist_ok=True)
    (ROOT / f"{args.name}.json").write_text(json.dumps(result, indent=2) + "\n")
    write_summary()
    print(f"{args.name} on validation fold {args.fold}: {fmt_rate(result)}")
    return 0


if __name__ == "__main__":
    run_main(main)
