"""A paper table: every row (a method, optionally with another flaw) x every family, >= 3 seeds.

Each cell trains its method from the family's preset (seeds as a vmapped axis), evaluates each
seed on the held-out fold and appends a row to ``results/NAME.md`` / ``.json`` (and redraws the
bar chart ``results/NAME.png``, :func:`leafjax.plots.table_bars`) as soon as it is measured, so an
interrupted run keeps what it measured and a rerun of some cells keeps the rest.
Run dirs go under ``results/runs/NAME/FAMILY/ROW`` (so ``eval.py`` can re-check any of them).
``--stage train`` only trains (resuming, e.g. across 10-minute accelerator calls) and ``--stage
eval`` only evaluates what was trained and writes the table, so the two can run on different machines;
``--stage data`` only records the cells' datasets (on a CPU, say, to pack and carry to the GPU).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from experiments.common import (
    RESULTS,
    aggregate,
    device,
    evaluate_seeds,
    fmt_rate,
    record_dataset,
    seed_dirs,
    train_method,
    write,
)
from leafjax import checkpoint, progress
from leafjax.algorithms import algorithm
from leafjax.config import canonical_json, identity, to_dict
from leafjax.plots import read_metrics, table_bars
from leafjax.presets import get_preset

TRAIN_RECORD = "train.json"  # beside a cell's seed run dirs: the training's device and wall time


@dataclass(frozen=True)
class Row:
    label: str
    method: str
    paper: dict  # family -> the paper's success rate in % (families absent: not in the paper)
    flaw: str | None = None  # another flaw than the preset's (e.g. "mixed" demos)
    init_from: dict = field(default_factory=dict)  # family -> the row (key) whose theta starts each seed
    config: dict = field(default_factory=dict)  # family -> Config fields of this cell over its preset's
    data: dict = field(default_factory=dict)  # family -> DataConfig fields of this cell over its preset's
    variant: str = ""  # names a second row of the same method and flaw (its config differs) in the key

    @property
    def key(self) -> str:
        return "+".join([self.method] + [part for part in (self.flaw, self.variant) if part])


@dataclass(frozen=True)
class Table:
    name: str
    title: str
    presets: dict  # family -> preset name
    rows: list[Row] = field(default_factory=list)

    def row(self, key: str) -> Row:
        return {r.key: r for r in self.rows}[key]


def cell_config(table: Table, family: str, row: Row, iterations: int | None):
    """A cell's config: its family's preset, the row's method, fields and dataset fields over it;
    ``iterations`` (a smoke test's) over a row's own."""
    cfg = dataclasses.replace(get_preset(table.presets[family]), method=row.method, **row.config.get(family, {}))
    cfg = dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, **row.data.get(family, {})))
    if iterations is not None:
        cfg = dataclasses.replace(cfg, iterations=iterations)
    if family in row.init_from:  # seed s starts from seed s of that row's cell (trained first: rows go in order)
        source = cell_root(table, family, table.row(row.init_from[family])) / "seed{seed}"
        cfg = dataclasses.replace(cfg, init_from=str(source))
    return cfg if row.flaw is None else dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, flaw=row.flaw))


def config_fingerprint(cfg) -> str:
    """A short hash of a cell's config, the same for all its seeds: the definition a row was evaluated under
    (fields added since, at their old value, left out: a new option marks no evaluated cell stale)."""
    return hashlib.sha256(canonical_json(identity(dataclasses.replace(cfg, seed=0))).encode()).hexdigest()[:12]


def config_changes(trained, cfg) -> list[str]:
    """The fields (``data.flaw``, say) in which a run's config differs from ``cfg``, its seed aside."""
    def flat(c):
        d = to_dict(dataclasses.replace(c, seed=0))
        return {**{k: v for k, v in d.items() if k != "data"}, **{f"data.{k}": v for k, v in d["data"].items()}}
    old, new = flat(trained), flat(cfg)
    return sorted(k for k in old.keys() | new.keys() if old.get(k) != new.get(k))


def cell_root(table: Table, family: str, row: Row) -> Path:
    return RESULTS / "runs" / table.name / family / row.key


def train_cell(table: Table, family: str, row: Row, seeds, iterations: int | None, quiet: bool = False) -> None:
    """Trains a cell's seeds, resuming their run dirs (:func:`train_recorded`)."""
    train_recorded(cell_config(table, family, row, iterations), seeds, cell_root(table, family, row), quiet)


def train_recorded(cfg, seeds, root: Path, quiet: bool = False) -> None:
    """Trains ``cfg``'s seeds in ``root/seedS`` (one vmapped run) and records, in ``train.json`` beside them,
    which seeds were trained and on which devices, so that an evaluation elsewhere (``--stage eval`` on
    another machine, say) can report it and :func:`train_wall`.  Seeds trained in separate calls
    (``--seeds 0 1``, then ``--seeds 2``) add up in one record.  It is written first, so a run killed
    mid-training and resumed later still names both devices."""
    record = read_train_record(root) or {"seeds": [], "devices": []}
    split = [r for r in train_runs(record) if set(r) & set(seeds) and set(r) != set(seeds)]
    if split:  # train_wall sums the runs' walls: a seed trained in two groupings would be counted wrong
        raise SystemExit(f"{root}: seeds {list(seeds)} overlap the runs {split} that trained before; "
                         "resume each run with its own seeds")
    record["seeds"] = sorted(set(record["seeds"]) | set(seeds))
    record["runs"] = [r for r in train_runs(record) if not set(r) & set(seeds)] + [list(seeds)]
    if device() not in record["devices"]:
        record["devices"].append(device())
    write_train_record(root, record)
    _, wall = train_method(cfg, seeds, root, quiet=quiet)
    write_train_record(root, {**record, "last_call_wall_s": round(wall, 1)})


def read_train_record(root: Path) -> dict | None:
    path = root / TRAIN_RECORD
    return json.loads(path.read_text()) if path.exists() else None


def write_train_record(root: Path, record: dict) -> None:
    root.mkdir(parents=True, exist_ok=True)
    (root / TRAIN_RECORD).write_text(json.dumps(record, indent=2) + "\n")


def train_runs(record: dict) -> list[list[int]]:
    """The seed sets that trained together (one vmapped run each); older records had one."""
    return record.get("runs", [record["seeds"]])


def train_wall(root: Path, record: dict) -> float:
    """The meta-training loops' wall time over all their calls, compiles included: metrics.csv's last
    wall_time, summed over the runs that trained the seeds; for methods without a loop (bc-many's
    fit, bc-few's nothing), the last call's."""
    paths = [seed_dirs(root, run[:1])[0] / "metrics.csv" for run in train_runs(record)]
    columns = [read_metrics(p).get("wall_time") for p in paths if p.exists()]
    walls = [c[-1] for c in columns if c]
    return round(sum(walls), 1) if walls else record.get("last_call_wall_s", 0.0)


def eval_cell(table: Table, family: str, row: Row, seeds, episodes: int, iterations: int | None) -> dict:
    """Evaluates a trained cell's seeds on the held-out fold: the table's row."""
    cfg = cell_config(table, family, row, iterations)
    root = cell_root(table, family, row)
    record = read_train_record(root)
    missing = sorted(set(seeds) - set(record["seeds"] if record else []))
    if missing:
        raise SystemExit(f"{root}: seeds {missing} not trained (run --stage train first)")
    dirs = seed_dirs(root, seeds)
    for d in dirs:  # a row stands for its current definition only if its checkpoints trained under it
        changed = config_changes(checkpoint.read_config(d), cfg)
        if changed:
            raise SystemExit(f"{d}: trained with another config than the cell's now (fields {', '.join(changed)}); "
                             "train the cell again under its current definition (a fresh run dir)")
    results = evaluate_seeds(dirs, episodes)
    reached = sorted({r["checkpoint_iteration"] for r in results if r["checkpoint_iteration"] is not None})
    return {"family": family, "row": row.label, "key": row.key, "method": row.method, "flaw": cfg.data.flaw,
            "policy": cfg.policy, "config": config_fingerprint(cfg), "stale": None,
            "paper": row.paper.get(family, "-"), "init_from": row.init_from.get(family),
            "device": " + ".join(record["devices"]), "eval_device": device(), "train_wall_s": train_wall(root, record),
            "iterations": cfg.iterations if algorithm(cfg.method).meta_learned else None, "checkpoint_iterations": reached,
            "run_dirs": [str(d) for d in dirs], **aggregate(results)}


def previous_rows(table: Table, seeds, episodes: int, redo: set, iterations: int | None = None) -> list[dict]:
    """Cells of an earlier run with the same seeds and episodes that this run does not redo, each marked
    with :func:`staleness` (``stale``: why it no longer stands for its row, or None)."""
    path = RESULTS / f"{table.name}.json"
    if not path.exists():
        return []
    old = json.loads(path.read_text())
    if old.get("seeds") != list(seeds) or old.get("episodes_per_seed") != episodes:
        return []
    kept = [r for r in old["rows"] if (r["family"], r.get("key", r["method"])) not in redo]
    return [{**r, "stale": staleness(table, r, iterations)} for r in kept]


def staleness(table: Table, cell: dict, iterations: int | None = None) -> str | None:
    """Why an evaluated cell no longer stands for the table's row of its key (None: it does): the row
    is gone, its config was not recorded when it was evaluated, or the row is now defined otherwise."""
    rows = {r.key: r for r in table.rows}
    row = rows.get(cell.get("key", cell["method"]))
    if row is None or cell["family"] not in row.paper:
        return "not a row of the table now"
    if not cell.get("config"):
        return "evaluated before configs were fingerprinted: not checked against the row's definition"
    if cell["config"] != config_fingerprint(cell_config(table, cell["family"], row, iterations)):
        return "the row's config changed after this was evaluated: evaluate it again"
    return None


def trained_iterations(row: dict) -> str:
    """``done/planned`` meta-iterations of a row's checkpoints ('-' without meta-training)."""
    done = row.get("checkpoint_iterations") or []
    if not done or not row.get("iterations"):
        return "-"
    return "/".join(map(str, ("-".join(map(str, done)) if len(done) > 1 else done[0], row["iterations"])))


def write_table(table: Table, payload: dict, root: Path | None = None) -> None:
    root = RESULTS if root is None else root
    lines = [
        f"# {table.title}",
        "",
        f"Success rate in %, mean over seeds {payload['seeds']}, {payload['episodes_per_seed']} episodes per seed; "
        "[95% Wilson interval of the pooled episodes] (seeds: 95% t-interval over seeds). "
        "Wall time is the training of all seeds (one vmapped run, or the sum of the runs that trained them), on the device named.",
        "",
        "| method | family | demos | paper | ours | iterations | train wall (s) | device |",
        "|---|---|---|---|---|---|---|---|",
    ]
    notes = {}  # reason -> its footnote number
    order = {r.key: i for i, r in enumerate(table.rows)}
    families = list(table.presets)
    cells = sorted(payload["rows"], key=lambda r: (families.index(r["family"]), order.get(r.get("key", r["method"]), 99)))
    for r in cells:
        init = f", θ from `{r['init_from']}`" if r.get("init_from") else ""
        policy = f", {r['policy']} policy" if r.get("policy", "mlp") != "mlp" else ""
        stale = f" [{notes.setdefault(r['stale'], len(notes) + 1)}]" if r.get("stale") else ""
        lines.append(f"| {r['row']} (`{r['method']}`{policy}{init}){stale} | {r['family']} | {r.get('flaw', '')} | {r['paper']} | "
                     f"{fmt_rate(r)} | {trained_iterations(r)} | {r['train_wall_s']} | {r['device']} |")
    if notes:
        lines += ["", "Rows marked [n] may not stand for the table's row now:"]
        lines += [f"[{n}] {reason}." for reason, n in notes.items()]
    ordered = {**payload, "rows": cells}  # the JSON in the table's order too, whichever rows were rerun
    write(table.name, ordered, "\n".join(lines) + "\n", quiet=True, root=root)
    table_bars(ordered, root / f"{table.name}.png", table.title)


def main(table: Table, doc: str) -> None:
    p = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--families", nargs="+", default=list(table.presets), choices=list(table.presets))
    p.add_argument("--rows", nargs="+", default=[r.key for r in table.rows], choices=[r.key for r in table.rows],
                   help="rows by method (method+flaw for a row with other demos, +variant for a second config)")
    p.add_argument("--iterations", type=int, default=None, help="override the presets' (smoke tests only)")
    p.add_argument("--stage", choices=["all", "train", "eval", "data"], default="all",
                   help="train: only train the cells (resuming their run dirs), e.g. on the GPU; eval: only evaluate "
                        "trained cells and write the table, e.g. on a CPU; all: both; data: only record the cells' "
                        "datasets (printing their folders), e.g. to carry them to the GPU")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    args = p.parse_args()
    progress.set_quiet(args.quiet)
    cells = [(f, table.row(k)) for f in args.families for k in args.rows if f in table.row(k).paper]
    if args.stage == "data":
        for family, row in cells:
            print(record_dataset(cell_config(table, family, row, args.iterations)))
        return
    if args.stage == "train":
        for family, row in progress.bar(cells, desc=f"{table.name} (training)", unit="row"):
            train_cell(table, family, row, args.seeds, args.iterations, quiet=args.quiet)
        return
    redo = {(f, r.key) for f, r in cells}
    payload = {"title": table.title, "seeds": args.seeds, "episodes_per_seed": args.episodes,
               "rows": previous_rows(table, args.seeds, args.episodes, redo, args.iterations)}
    for r in payload["rows"]:
        if r["stale"]:
            print(f"warning: {table.name} keeps {r['family']} {r.get('key', r['method'])}, marked: {r['stale']}")
    bar = progress.bar(cells, desc=table.name, unit="row")
    for family, row in bar:
        if args.stage == "all":
            train_cell(table, family, row, args.seeds, args.iterations, quiet=args.quiet)
        result = eval_cell(table, family, row, args.seeds, args.episodes, args.iterations)
        payload["rows"].append(result)
        bar.write(f"{family} {row.key}: {fmt_rate(result)} after {result['train_wall_s']:.0f} s of training")
        write_table(table, payload)  # after every row, so an interrupted run keeps what it measured
