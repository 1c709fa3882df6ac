"""Fresh seeds of a preset, trained by the preset alone and scored once (docs/protocol.md).

    python -m experiments.seeds --preset door-gesture --seeds 100 101 102 103 104
    python -m experiments.seeds --preset door-gesture --seeds 0 1 2 --validation-fold 3   # development
    python -m experiments.seeds --preset point_nav-biased --method meta-imitation         # a baseline's row

Each seed's config is ``get_preset(P)`` with only its seed changed (and, for development, the
validation fold kept out of training); ``--method`` scores a table's other row of the preset (a
baseline), written as ``P+METHOD``.  The seeds train as one vmapped run under
``results/runs/recipes/P/seedS`` (``--stage train``, resumable across calls), then each is evaluated
once on the held-out fold (or the validation fold), with the same checkpoint's ``--inner-steps 0``
control beside it (``--stage eval``).  The result is ``results/seeds/P.json`` (development:
``results/seeds/validation/P.json``) and a summary table of every preset scored so far.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
from pathlib import Path

from experiments import common
from experiments.cells import config_fingerprint, read_train_record, train_recorded, train_wall
from experiments.common import aggregate, device, record_dataset
from leafjax import progress
from leafjax.config import Config
from leafjax.dataset import HELDOUT_FOLD
from leafjax.evaluate import evaluate_runs_at_steps
from leafjax.presets import get_preset, with_method
from leafjax.runs import run_config_changes
from leafjax.trainer import train_folds

# The bar each cell's every seed must reach (issue #60; the paper's figure less sampling slack):
# 0.95, but 0.90 where the paper itself reports 90 (reacher) or gives no figure (the mixed scene, and
# the Playground example of issue #64).
BAR = {"reacher-biased": 0.90, "mixed-mixed": 0.90, "playground_reacher": 0.90}
DEFAULT_BAR = 0.95
# The unadapted theta must not do the task by itself: at most this success with no inner step
# (a random one of three doors or boxes is 1/3).
CONTROL_BAR = 0.40
RUNS = Path("results/runs/recipes")


def seed_config(preset: str, seed: int, validation_fold: int | None, method: str | None = None) -> Config:
    """``get_preset(preset)`` with only ``seed`` changed (and the validation fold, for development; the
    method, for a baseline's row)."""
    cfg = dataclasses.replace(with_method(get_preset(preset), method or get_preset(preset).method), seed=seed)
    return cfg if validation_fold is None else dataclasses.replace(cfg, validation_fold=validation_fold)


def setting_value(text: str, old):
    """``--set``'s VALUE as the field's type: JSON (``4000``, ``0.003``, ``true``, ``[[1500, 0.1]]``) where it
    parses, else the text itself; a list becomes a tuple (of tuples) as tuple fields hold them."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError:
        return text
    if isinstance(old, tuple) and isinstance(value, list):
        return tuple(tuple(v) if isinstance(v, list) else v for v in value)
    return float(value) if isinstance(old, float) and isinstance(value, int) else value


def with_settings(cfg: Config, settings: list[str]) -> Config:
    """``cfg`` with each ``FIELD=VALUE`` (``data.FIELD=VALUE`` for the dataset's) set: a development
    candidate, scored on the validation fold before a preset adopts it."""
    for setting in settings:
        key, sep, value = setting.partition("=")
        section, _, field = key.rpartition(".")
        owner = cfg.data if section == "data" else cfg
        if not sep or section not in ("", "data") or field not in {f.name for f in dataclasses.fields(owner)}:
            raise SystemExit(f"--set {setting}: expected FIELD=VALUE or data.FIELD=VALUE with a field of the config")
        new = dataclasses.replace(owner, **{field: setting_value(value, getattr(owner, field))})
        cfg = dataclasses.replace(cfg, data=new) if section == "data" else new
    return cfg


def cell_name(preset: str, method: str | None, settings: list[str] = ()) -> str:
    """What a result and its run dirs are called: the preset, or ``P+METHOD`` for another row of it, and
    ``~FIELD-VALUE`` for each setting of a development candidate."""
    name = preset if method is None or method == get_preset(preset).method else f"{preset}+{method}"
    return name + "".join(f"~{key.rpartition('.')[2]}-{value}" for key, _, value in (s.partition("=") for s in settings))


def run_root(runs: Path, preset: str, validation_fold: int | None) -> Path:
    return runs / (preset if validation_fold is None else f"{preset}-validation{validation_fold}")


def result_path(out: Path, preset: str, validation_fold: int | None) -> Path:
    return (out if validation_fold is None else out / "validation") / f"{preset}.json"


def bar(name: str) -> float:
    """The bar of a cell: its preset's, for a baseline's row (``P+METHOD``) or a candidate (``P~...``) too."""
    return BAR.get(re.split(r"[+~]", name)[0], DEFAULT_BAR)


def seed_record(adapted: dict, control: dict) -> dict:
    """One seed's line of the result: its adapted success and the unadapted control's."""
    return {
        "seed": adapted["train_seed"],
        "checkpoint_iteration": adapted["checkpoint_iteration"],
        "successes": adapted["successes"],
        "episodes": adapted["episodes"],
        "success_rate": adapted["success_rate"],
        "ci95": adapted["ci95"],
        "control": {"successes": control["successes"], "success_rate": control["success_rate"]},
    }


def verdict(preset: str, seeds: list[dict]) -> dict:
    """Whether every seed reached the preset's bar and every control stayed at or under CONTROL_BAR."""
    below = [s["seed"] for s in seeds if s["success_rate"] < bar(preset)]
    controls = [s["seed"] for s in seeds if s["control"]["success_rate"] > CONTROL_BAR]
    return {"bar": bar(preset), "control_bar": CONTROL_BAR, "seeds_below_bar": below,
            "controls_above_bar": controls, "passes": not below and not controls}


def evaluate(name: str, dirs: list[Path], cfg: Config, episodes: int, root: Path) -> dict:
    """Each seed of cell ``name`` once on the fold it is scored on, adapted and with no inner step, in one
    program; the bar is the preset's method's (a baseline's row is reported against none)."""
    fold = HELDOUT_FOLD if cfg.validation_fold is None else cfg.validation_fold
    adapted, control = evaluate_runs_at_steps(dirs, [None, 0], fold=fold, episodes=episodes, log=lambda *_: None)
    seeds = [seed_record(a, c) for a, c in zip(adapted, control)]
    record = read_train_record(root) or {}
    preset = re.split(r"[+~]", name)[0]
    baseline = "+" in name
    return {
        "preset": preset,
        "method": cfg.method,
        "cell": name,
        "config_fingerprint": config_fingerprint(cfg),
        "fold": fold,
        "validation": cfg.validation_fold is not None,
        "train_folds": train_folds(cfg),
        "iterations": cfg.iterations,
        "seeds": seeds,
        "summary": aggregate(seeds),
        "control_summary": aggregate([s["control"] | {"episodes": s["episodes"]} for s in seeds]),
        **({"bar": None, "passes": None} if baseline else verdict(preset, seeds)),
        "train_devices": record.get("devices", []),
        "train_wall_s": round(train_wall(root, record), 1) if record else None,
        "eval_device": device(),
    }


def summary_table(folder: Path) -> str:
    """A markdown table of every result in ``folder``: each seed's held-out success and control."""
    rows = ["| cell | fold | bar | seeds: success (control) | mean [seed t-interval] [pooled Wilson] | passes |",
            "|---|---|---|---|---|---|"]
    for path in sorted(folder.glob("*.json")):
        r = json.loads(path.read_text())
        passes = {True: "yes", False: "no", None: "-"}[r["passes"]]
        per_seed = ", ".join(f"{s['seed']}: {s['success_rate']:.3f} ({s['control']['success_rate']:.3f})"
                             for s in r["seeds"])
        agg = r["summary"]
        rows.append(f"| {r.get('cell', r['preset'])} | {r['fold']} | {r['bar'] or '-'} | {per_seed} | {agg['mean']:.3f} "
                    f"{agg['seed_ci95']} {agg['pooled_ci95']} | {passes} |")
    return "\n".join(rows) + "\n"


def write_result(path: Path, result: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2) + "\n")
    (path.parent / "summary.md").write_text(summary_table(path.parent))


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m experiments.seeds", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--preset", required=True)
    p.add_argument("--seeds", type=int, nargs="+", default=[100, 101, 102, 103, 104])
    p.add_argument("--method", default=None, help="another row of the preset's table (a baseline)")
    p.add_argument("--validation-fold", type=int, default=None,
                   help="development: keep this fold out of training and score on it (docs/protocol.md)")
    p.add_argument("--set", dest="settings", action="append", default=[], metavar="FIELD=VALUE",
                   help="a development candidate's setting (with --validation-fold only; repeatable)")
    p.add_argument("--stage", choices=["all", "data", "train", "eval"], default="all")
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--runs", type=Path, default=None, help=f"where the run dirs go (default {RUNS})")
    p.add_argument("--out", type=Path, default=None, help="where the JSON goes (default results/seeds)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    return p


def run_cell(preset: str, method: str | None = None, seeds=(100, 101, 102, 103, 104), validation_fold=None,
             stage: str = "all", episodes: int = 200, runs: Path | None = None, out: Path | None = None,
             settings: list[str] = (), quiet: bool = False) -> Path | None:
    """Trains (``stage`` train), evaluates (eval) or both (all) one cell's seeds, or records its dataset
    (data); returns the result's path once evaluated."""
    if settings and validation_fold is None:
        raise SystemExit("--set makes a development candidate: it is scored on --validation-fold, never the held-out "
                         "fold (a preset adopts it before its fresh seeds train)")
    out, runs = out or common.RESULTS / "seeds", runs or RUNS
    cfgs = [with_settings(seed_config(preset, s, validation_fold, method), settings) for s in seeds]
    cfg = cfgs[0]
    train_folds(cfg)  # a bad --validation-fold fails before anything is recorded
    name = cell_name(preset, method, settings)
    root = run_root(runs, name, validation_fold)
    dirs = [root / f"seed{s}" for s in seeds]
    for d, c in zip(dirs, cfgs):
        diff = run_config_changes(d, c, ignore=())
        if diff:
            raise SystemExit(f"{d} holds a run with another config ({', '.join(diff)}): not this preset's seed")
    if stage == "data":
        print(record_dataset(cfg))
        return None
    if stage in ("all", "train"):
        train_recorded(cfg, list(seeds), root, quiet=quiet)
    if stage not in ("all", "eval"):
        return None
    record = read_train_record(root)
    missing = sorted(set(seeds) - set(record["seeds"] if record else []))
    if missing:
        raise SystemExit(f"{root}: seeds {missing} not trained (run --stage train first)")
    path = result_path(out, name, validation_fold)
    write_result(path, evaluate(name, dirs, cfg, episodes, root))
    return path


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    progress.set_quiet(args.quiet)
    path = run_cell(args.preset, args.method, args.seeds, args.validation_fold, args.stage, args.episodes, args.runs,
                    args.out, args.settings, args.quiet)
    if path is not None:
        print((path.parent / "summary.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
