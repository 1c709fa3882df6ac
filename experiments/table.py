"""A paper table: every row (a method, optionally with another flaw) x every family, >= 3 seeds.

Each cell trains its method from the family's preset (seeds as a vmapped axis), evaluates each
seed on the held-out fold and appends a row to ``results/NAME.md`` / ``.json`` (and redraws the
bar chart ``results/NAME.png``, :func:`leafjax.plots.table_bars`) as soon as it is measured, so an
interrupted run keeps what it measured and a rerun of some cells keeps the rest.
Run dirs go under ``results/runs/NAME/FAMILY/ROW`` (so ``eval.py`` can re-check any of them).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from dataclasses import dataclass, field

from experiments.common import RESULTS, aggregate, device, evaluate_seeds, fmt_rate, train_method, write
from leafjax import progress
from leafjax.plots import table_bars
from leafjax.presets import get_preset


@dataclass(frozen=True)
class Row:
    label: str
    method: str
    paper: dict  # family -> the paper's success rate in % (families absent: not in the paper)
    flaw: str | None = None  # another flaw than the preset's (e.g. "mixed" demos)

    @property
    def key(self) -> str:
        return self.method if self.flaw is None else f"{self.method}+{self.flaw}"


@dataclass(frozen=True)
class Table:
    name: str
    title: str
    presets: dict  # family -> preset name
    rows: list[Row] = field(default_factory=list)

    def row(self, key: str) -> Row:
        return {r.key: r for r in self.rows}[key]


def cell_config(table: Table, family: str, row: Row, iterations: int | None):
    cfg = dataclasses.replace(get_preset(table.presets[family], iterations=iterations), method=row.method)
    return cfg if row.flaw is None else dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, flaw=row.flaw))


def run_cell(table: Table, family: str, row: Row, seeds, episodes: int, iterations: int | None,
             quiet: bool = False) -> dict:
    cfg = cell_config(table, family, row, iterations)
    dirs, wall = train_method(cfg, seeds, RESULTS / "runs" / table.name / family / row.key, quiet=quiet)
    agg = aggregate(evaluate_seeds(dirs, episodes))
    return {"family": family, "row": row.label, "key": row.key, "method": row.method, "flaw": cfg.data.flaw,
            "paper": row.paper.get(family, "-"), "device": device(), "train_wall_s": round(wall, 1),
            "run_dirs": [str(d) for d in dirs], **agg}


def previous_rows(table: Table, seeds, episodes: int, redo: set) -> list[dict]:
    """Cells of an earlier run with the same seeds and episodes that this run does not redo."""
    path = RESULTS / f"{table.name}.json"
    if not path.exists():
        return []
    old = json.loads(path.read_text())
    if old.get("seeds") != list(seeds) or old.get("episodes_per_seed") != episodes:
        return []
    return [r for r in old["rows"] if (r["family"], r.get("key", r["method"])) not in redo]


def write_table(table: Table, payload: dict) -> None:
    lines = [
        f"# {table.title}",
        "",
        f"Success rate in %, mean over seeds {payload['seeds']}, {payload['episodes_per_seed']} episodes per seed; "
        "[95% Wilson interval of the pooled episodes] (seeds: 95% t-interval over seeds). "
        "Wall time is the training of all seeds together (one vmapped run), on the device named.",
        "",
        "| method | family | demos | paper | ours | train wall (s) | device |",
        "|---|---|---|---|---|---|---|",
    ]
    order = {r.key: i for i, r in enumerate(table.rows)}
    families = list(table.presets)
    cells = sorted(payload["rows"], key=lambda r: (families.index(r["family"]), order.get(r.get("key", r["method"]), 99)))
    for r in cells:
        lines.append(f"| {r['row']} (`{r['method']}`) | {r['family']} | {r.get('flaw', '')} | {r['paper']} | "
                     f"{fmt_rate(r)} | {r['train_wall_s']} | {r['device']} |")
    write(table.name, payload, "\n".join(lines) + "\n", quiet=True)
    table_bars({**payload, "rows": cells}, RESULTS / f"{table.name}.png", table.title)


def main(table: Table, doc: str) -> None:
    p = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--families", nargs="+", default=list(table.presets), choices=list(table.presets))
    p.add_argument("--rows", nargs="+", default=[r.key for r in table.rows], choices=[r.key for r in table.rows],
                   help="rows by method (method+flaw for a row with other demos)")
    p.add_argument("--iterations", type=int, default=None, help="override the presets' (smoke tests only)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    args = p.parse_args()
    progress.set_quiet(args.quiet)
    cells = [(f, table.row(k)) for f in args.families for k in args.rows if f in table.row(k).paper]
    redo = {(f, r.key) for f, r in cells}
    payload = {"title": table.title, "seeds": args.seeds, "episodes_per_seed": args.episodes,
               "rows": previous_rows(table, args.seeds, args.episodes, redo)}
    bar = progress.bar(cells, desc=table.name, unit="row")
    for family, row in bar:
        result = run_cell(table, family, row, args.seeds, args.episodes, args.iterations, quiet=args.quiet)
        payload["rows"].append(result)
        bar.write(f"{family} {row.key}: {fmt_rate(result)} in {result['train_wall_s']:.0f} s")
        write_table(table, payload)  # after every row, so an interrupted run keeps what it measured
