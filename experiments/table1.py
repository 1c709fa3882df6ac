"""Table 1: success from demos biased by 10 cm, point_nav and reacher, every method, >= 3 seeds.

``python -m experiments.table1 [--seeds 0 1 2] [--episodes 200] [--families point_nav reacher]``
trains each method from its family's ``*-biased`` preset (seeds as a vmapped axis), evaluates each
seed on the held-out fold and writes ``results/table1.md`` and ``results/table1.json``.  Run dirs
go under ``results/runs/table1/`` (so ``eval.py`` can re-check any of them).

meta-imitation-masked is the paper's "half of the state space" variant: meta-trained only on tasks
whose goal lies in the left half of the plane (x < 0), evaluated on all held-out tasks.
"""

from __future__ import annotations

import argparse
import json

from experiments.common import RESULTS, aggregate, device, evaluate_seeds, fmt_rate, train_method, with_method, write
from leafjax import progress
from leafjax.plots import table1_bars
from leafjax.presets import get_preset

# (row label, method, paper's point_nav %, paper's reacher %)
ROWS = [
    ("learning from scratch (few-shot)", "bc-few", 0, 0),
    ("learning from scratch (many)", "bc-many", 0, 0),
    ("meta-imitation", "meta-imitation", 100, 90),
    ("meta-imitation (masked-states)", "meta-imitation-masked", 100, 60),
    ("LeaF (ours)", "leaf-metric", 100, 90),
]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--families", nargs="+", default=["point_nav", "reacher"])
    p.add_argument("--methods", nargs="+", default=[m for _, m, _, _ in ROWS])
    p.add_argument("--iterations", type=int, default=None, help="override the presets' (smoke tests only)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    args = p.parse_args()
    progress.set_quiet(args.quiet)
    payload = {"seeds": args.seeds, "episodes_per_seed": args.episodes, "rows": previous_rows(args)}
    by_method = {m: (label, pn, re) for label, m, pn, re in ROWS}
    rows = progress.bar([(f, m) for f in args.families for m in args.methods], desc="Table 1", unit="row")
    for family, method in rows:
        base = get_preset(f"{family}-biased", iterations=args.iterations)
        label, paper_pn, paper_re = by_method[method]
        dirs, wall = train_method(with_method(base, method), args.seeds, RESULTS / "runs" / "table1" / family / method,
                                  quiet=args.quiet)
        agg = aggregate(evaluate_seeds(dirs, args.episodes))
        paper = paper_pn if family == "point_nav" else paper_re
        payload["rows"].append({"family": family, "row": label, "method": method, "paper": paper,
                                "device": device(), "train_wall_s": round(wall, 1),
                                "run_dirs": [str(d) for d in dirs], **agg})
        rows.write(f"{family} {method}: {fmt_rate(agg)} in {wall:.0f} s")
        write_table(payload, args)  # after every row, so an interrupted run keeps what it measured


def previous_rows(args) -> list[dict]:
    """Rows of an earlier run with the same seeds and episodes that this run does not redo."""
    path = RESULTS / "table1.json"
    if not path.exists():
        return []
    old = json.loads(path.read_text())
    if old.get("seeds") != args.seeds or old.get("episodes_per_seed") != args.episodes:
        return []
    redo = {(f, m) for f in args.families for m in args.methods}
    return [{"device": old.get("device", "?"), **r} for r in old["rows"] if (r["family"], r["method"]) not in redo]


def write_table(payload: dict, args) -> None:
    lines = [
        "# Table 1: demos biased by 10 cm (held-out fold)",
        "",
        f"Success rate in %, mean over seeds {args.seeds}, {args.episodes} episodes per seed; "
        "[95% Wilson interval of the pooled episodes] (seeds: 95% t-interval over seeds). "
        "Wall time is the training of all seeds together (one vmapped run), on the device named.",
        "",
        "| method | family | paper | ours | train wall (s) | device |",
        "|---|---|---|---|---|---|",
    ]
    order = {m: i for i, (_, m, _, _) in enumerate(ROWS)}
    for r in sorted(payload["rows"], key=lambda r: (r["family"] != "point_nav", order[r["method"]])):
        lines.append(f"| {r['row']} (`{r['method']}`) | {r['family']} | {r['paper']} | {fmt_rate(r)} | "
                     f"{r['train_wall_s']} | {r['device']} |")
    write("table1", payload, "\n".join(lines) + "\n", quiet=True)
    table1_bars(payload, RESULTS / "table1.png")


if __name__ == "__main__":
    main()
