"""A paper table: one row per row of the paper's table, each cell a preset's row under the protocol.

Each cell is a preset (its family's, or the row's own) trained by ``experiments.seeds``: fresh seeds
100-104 on folds 0-3, each scored once on held-out fold 4 with the ``--inner-steps 0`` control beside
it, into ``results/seeds/CELL.json`` (CELL the preset, or ``P+METHOD`` for a baseline's row).  The table
(``results/NAME.md`` / ``.json`` and the bar chart ``results/NAME.png``) is rebuilt from those files:
``--stage train`` trains the cells (resuming, e.g. across 10-minute accelerator calls), ``--stage eval``
scores what was trained, ``--stage render`` only rebuilds the table, ``--stage data`` only records the
cells' datasets.  A cell whose file was scored under another definition than its row's now is marked.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

from experiments import seeds as protocol
from experiments.cells import config_fingerprint
from experiments.common import RESULTS, fmt_rate, write
from leafjax import progress
from leafjax.plots import table_bars
from leafjax.presets import get_preset, with_method


@dataclass(frozen=True)
class Row:
    label: str
    method: str
    paper: dict  # family -> the paper's success rate in % (families absent: not in the paper)
    presets: dict = field(default_factory=dict)  # family -> the row's own preset (e.g. door-mixed), else the table's

    @property
    def key(self) -> str:
        return self.method if not self.presets else f"{self.method}+{'+'.join(sorted(set(self.presets.values())))}"


@dataclass(frozen=True)
class Table:
    name: str
    title: str
    presets: dict  # family -> preset name
    rows: list[Row] = field(default_factory=list)

    def row(self, key: str) -> Row:
        return {r.key: r for r in self.rows}[key]


def row_preset(table: Table, family: str, row: Row) -> str:
    return row.presets.get(family, table.presets[family])


def cell_config(table: Table, family: str, row: Row, iterations: int | None = None):
    """A cell's config: its preset's row of the row's method (``presets.with_method``); ``iterations``
    (a smoke test's) over the preset's."""
    cfg = with_method(get_preset(row_preset(table, family, row)), row.method)
    return cfg if iterations is None else dataclasses.replace(cfg, iterations=iterations)


def cell_name(table: Table, family: str, row: Row) -> str:
    """The cell's name in results/seeds: its preset, or ``P+METHOD`` for another method's row."""
    return protocol.cell_name(row_preset(table, family, row), row.method)


def cells(table: Table, families=None, keys=None) -> list[tuple[str, Row]]:
    return [(f, r) for f in (families or table.presets) for r in table.rows
            if f in r.paper and (keys is None or r.key in keys)]


def table_row(table: Table, family: str, row: Row, results: Path) -> dict:
    """A row of the table from its cell's results/seeds file (``measured`` False where there is none yet)."""
    path = protocol.result_path(results, cell_name(table, family, row), None)
    base = {"family": family, "row": row.label, "key": row.key, "method": row.method, "cell": cell_name(table, family, row),
            "paper": row.paper.get(family, "-")}
    if not path.exists():
        return {**base, "measured": False}
    r = json.loads(path.read_text())
    current = config_fingerprint(cell_config(table, family, row))
    stale = None if r["config_fingerprint"] == current else "scored under another definition than the row's now"
    return {**base, **r["summary"], "measured": True, "stale": stale, "seeds": r["seeds"],
            "control_mean": r["control_summary"]["mean"], "bar": r["bar"], "passes": r["passes"],
            "iterations": r["iterations"], "train_wall_s": r["train_wall_s"], "device": " + ".join(r["train_devices"])}


def per_seed(row: dict) -> str:
    return ", ".join(f"{s['success_rate']:.3f}" for s in row["seeds"])


def render(table: Table, results: Path = RESULTS / "seeds", root: Path = RESULTS) -> dict:
    """Writes ``root/NAME.md``, ``.json`` and ``.png`` from the cells' results/seeds files; the payload."""
    rows = [table_row(table, f, r, results) for f, r in cells(table)]
    lines = [f"# {table.title}", "",
             "Success rate in %, mean over the fresh seeds, 200 episodes each on held-out fold 4 (docs/protocol.md); "
             "[95% Wilson interval of the pooled episodes] (seeds: 95% t-interval over seeds); each seed's rate, and "
             "the mean with no inner step (theta alone). Wall time is the training of all seeds, on the device named.",
             "", "| method | family | paper | ours | each seed | theta alone | bar: every seed | train wall (s) | device |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        label = f"{r['row']} (`{r['cell']}`)"
        if not r["measured"]:
            lines.append(f"| {label} | {r['family']} | {r['paper']} | not run yet | | | | | |")
            continue
        stale = " [stale]" if r["stale"] else ""
        passes = {True: f"yes ({r['bar']})", False: f"no ({r['bar']})", None: "-"}[r["passes"]]
        lines.append(f"| {label}{stale} | {r['family']} | {r['paper']} | {fmt_rate(r)} | {per_seed(r)} | "
                     f"{100 * r['control_mean']:.1f} | {passes} | {r['train_wall_s']} | {r['device']} |")
    if any(r.get("stale") for r in rows):
        lines += ["", "[stale]: scored under another definition than the row's now: train and score it again."]
    payload = {"title": table.title, "rows": rows}
    write(table.name, payload, "\n".join(lines) + "\n", quiet=True, root=root)
    measured = [r for r in rows if r["measured"]]
    if measured:
        table_bars({**payload, "rows": measured}, root / f"{table.name}.png", table.title)
    return payload


def main(table: Table, doc: str, argv=None) -> None:
    p = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, nargs="+", default=[100, 101, 102, 103, 104])
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--families", nargs="+", default=list(table.presets), choices=list(table.presets))
    p.add_argument("--rows", nargs="+", default=[r.key for r in table.rows], choices=[r.key for r in table.rows])
    p.add_argument("--stage", choices=["all", "train", "eval", "render", "data"], default="all",
                   help="train: only train the cells (resuming their run dirs), e.g. on the GPU; eval: score trained "
                        "cells, e.g. on a CPU; all: both; render: only rebuild the table from results/seeds; data: "
                        "only record the cells' datasets")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    args = p.parse_args(argv)
    progress.set_quiet(args.quiet)
    if args.stage != "render":
        for family, row in progress.bar(cells(table, args.families, args.rows), desc=table.name, unit="cell"):
            protocol.run_cell(row_preset(table, family, row), row.method, args.seeds, stage=args.stage,
                              episodes=args.episodes, quiet=args.quiet)
    if args.stage in ("all", "eval", "render"):
        render(table)
        print((RESULTS / f"{table.name}.md").read_text())
