"""Table 2's shipped checkpoints re-checked with ``eval.py``, on whatever machine runs it (issue 5).

    python -m experiments.recheck [CELL ...] [--episodes 200] [--out results/table2_recheck.jsonl]

Each CELL (default: every row of ``results/table2.json`` whose checkpoints ship under
``checkpoints/table2/FAMILY/ROW``; or names such as ``pick/leaf-critic+envs40-step470``) runs ``python
eval.py SEED_DIR --episodes N --inner-steps K 0`` per seed, K the run's inner steps, in a process of its
own as a user would.  A cell passes when the adapted pooled rate lands inside the table's pooled 95%
interval and theta alone (0 inner steps) is no better than chance: its pooled Wilson interval reaches
down to 1 / (the family's number of goals), a random door or box.  Each seed's two JSON lines are
appended to ``--out`` as they come, and a rerun skips the seeds already there (a killed run resumes);
``results/table2_recheck.md`` is redrawn from them.  Exit status 1 when a cell fails.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

from experiments.common import RESULTS
from leafjax.checkpoint import read_config
from leafjax.evaluate import wilson_interval
from tasks.registry import make

SHIPPED = Path("checkpoints/table2")
TABLE = RESULTS / "table2.json"


def shipped_rows(table: dict, cells: list[str] | None = None) -> list[dict]:
    """The table's rows whose checkpoints ship (``FAMILY/ROW`` names in ``cells`` only, if given)."""
    rows = {f"{r['family']}/{r['key']}": r for r in table["rows"] if (SHIPPED / r["family"] / r["key"]).is_dir()}
    unknown = sorted(set(cells or []) - set(rows))
    if unknown:
        raise SystemExit(f"error: no shipped Table 2 row {', '.join(unknown)} (shipped: {', '.join(rows)})")
    return [dict(r, cell=name) for name, r in rows.items() if not cells or name in cells]


def chance(family: str) -> float:
    """The rate of doing a random goal's task: 1 / (doors + boxes)."""
    fam = make(family)
    return 1.0 / (fam.n_doors + fam.n_boxes)


def verdict(table_ci: tuple[float, float], adapted: list[int], alone: list[int], episodes: int,
            chance_rate: float) -> dict:
    """Whether a cell's re-check holds: the pooled adapted rate inside the table's interval, and theta
    alone's pooled interval reaching down to chance (not better than a random goal)."""
    n = episodes * len(adapted)
    rate, alone_rate = sum(adapted) / n, sum(alone) / n
    alone_ci = wilson_interval(sum(alone), n)
    inside = table_ci[0] <= rate <= table_ci[1]
    at_chance = alone_ci[0] <= chance_rate
    return {"rate": rate, "inside": inside, "alone_rate": alone_rate, "alone_ci95": alone_ci,
            "at_chance": at_chance, "passed": inside and at_chance}


def eval_py(run_dir: Path, episodes: int) -> list[dict]:
    """``eval.py``'s two JSON lines for ``run_dir`` (its own inner steps, then 0), from a process of its own."""
    steps = read_config(run_dir).inner_steps
    cmd = [sys.executable, "eval.py", str(run_dir), "--episodes", str(episodes), "--inner-steps", str(steps), "0",
           "--quiet"]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode:
        raise SystemExit(f"error: {' '.join(cmd)} failed ({out.returncode}):\n{out.stderr[-2000:]}")
    lines = [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]
    return [dict(r, run_dir=str(run_dir)) for r in lines[-2:]]


def read_done(path: Path, episodes: int) -> dict[str, list[dict]]:
    """The seeds already re-checked in ``path`` at ``episodes``: run dir -> its two lines."""
    done: dict[str, list[dict]] = {}
    if path.exists():
        for line in path.read_text().splitlines():
            r = json.loads(line)
            if r["episodes"] == episodes:
                done.setdefault(r["run_dir"], []).append(r)
    return {d: rs for d, rs in done.items() if len(rs) == 2}


def recheck_cell(row: dict, episodes: int, out: Path) -> dict:
    """Every seed of ``row``'s shipped cell through ``eval.py`` (skipping those in ``out``), and its verdict."""
    done = read_done(out, episodes)
    per_seed = []
    for run_dir in sorted((SHIPPED / row["cell"]).glob("seed*")):
        lines = done.get(str(run_dir))
        if lines is None:
            t = time.perf_counter()
            lines = eval_py(run_dir, episodes)
            with out.open("a") as f:
                f.writelines(json.dumps(r) + "\n" for r in lines)
            print(f"  {run_dir}: {lines[0]['successes']} adapted, {lines[1]['successes']} alone of {episodes} "
                  f"({time.perf_counter() - t:.0f} s)", file=sys.stderr, flush=True)
        per_seed.append({r["inner_steps"] > 0: r["successes"] for r in lines})
    adapted, alone = [s[True] for s in per_seed], [s[False] for s in per_seed]
    rate = chance(row["family"])
    v = verdict(tuple(row["pooled_ci95"]), adapted, alone, episodes, rate)
    return dict(v, cell=row["cell"], table_rate=row["mean"], table_ci95=row["pooled_ci95"], adapted=adapted,
                alone=alone, episodes=episodes, chance=rate)


def markdown(checks: list[dict], seconds: float) -> str:
    pct = lambda x: f"{100 * x:.1f}"
    lines = ["# Table 2's shipped checkpoints through `eval.py` (`python -m experiments.recheck`)", "",
             f"{checks[0]['episodes']} episodes per seed of each run's held-out fold; adapted with the run's inner "
             "steps, then theta alone (0 steps). Passes: the adapted pooled rate inside the table's pooled 95% "
             "interval, and theta alone's pooled Wilson interval reaching down to chance (a random door or box). "
             f"{seconds:.0f} s for the cells re-run here.", "",
             "| cell | table | eval.py, adapted (per seed) | inside | theta alone (per seed) | chance | at chance | passed |",
             "|---|---|---|---|---|---|---|---|"]
    for c in checks:
        lo, hi = c["table_ci95"]
        alo, ahi = c["alone_ci95"]
        lines.append(f"| {c['cell']} | {pct(c['table_rate'])} [{pct(lo)}, {pct(hi)}] | {pct(c['rate'])} "
                     f"({', '.join(map(str, c['adapted']))}) | {'yes' if c['inside'] else '**no**'} | "
                     f"{pct(c['alone_rate'])} [{pct(alo)}, {pct(ahi)}] ({', '.join(map(str, c['alone']))}) | "
                     f"{pct(c['chance'])} | {'yes' if c['at_chance'] else '**no**'} | "
                     f"{'yes' if c['passed'] else '**no**'} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m experiments.recheck", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("cells", nargs="*", help="FAMILY/ROW names (default: every shipped row)")
    p.add_argument("--episodes", type=int, default=200, help="episodes per seed (at least 100)")
    p.add_argument("--out", type=Path, default=RESULTS / "table2_recheck.jsonl", help="JSON lines, two per seed")
    args = p.parse_args(argv)
    if args.episodes < 100:
        p.error("--episodes must be at least 100 (issue 5's re-check)")
    rows = shipped_rows(json.loads(TABLE.read_text()), args.cells)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    t, checks = time.perf_counter(), []
    for i, row in enumerate(rows):
        print(f"[{i + 1}/{len(rows)}] {row['cell']}", file=sys.stderr, flush=True)
        c = recheck_cell(row, args.episodes, args.out)
        checks.append(c)
        print(f"{c['cell']}: {100 * c['rate']:.1f} (table {100 * c['table_rate']:.1f}), theta alone "
              f"{100 * c['alone_rate']:.1f}: {'passed' if c['passed'] else 'FAILED'}", flush=True)
    report = args.out.with_suffix(".md")
    report.write_text(markdown(checks, time.perf_counter() - t))
    failed = [c["cell"] for c in checks if not c["passed"]]
    print(f"{len(checks) - len(failed)} of {len(checks)} cells passed; {report}" +
          (f"; failed: {', '.join(failed)}" if failed else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
