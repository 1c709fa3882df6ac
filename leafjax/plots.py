"""Pictures of runs and results: ``python -m leafjax.plots [RUN_DIR...] [--table results/table1.json]``.

- :func:`learning_curve`: ``RUN_DIR/learning_curve.png`` from its ``metrics.csv``: meta-training
  success before and after adaptation against the iteration and against wall time.  ``train.py``
  writes it at the end of every run.
- ``--window-means N`` and ``--summary COLUMN FIRST LAST`` print a run's training success per N
  iterations, or one column's total, median, first, least and largest over a stretch of iterations,
  in place of the curve: the figures README quotes from a run's ``metrics.csv``.
- :func:`table_bars`: ``results/NAME.png`` of a paper table (``experiments.table``; Table 1, Table 2),
  the paper's and our success of every row, with the 95% interval of the pooled held-out episodes.
  The table runners write it after every measured row.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import statistics
from pathlib import Path

CURVES = (("train_success", "after adaptation (sampled actions)"), ("pre_success", "before adaptation (θ alone)"))


def _pyplot():
    # matplotlib and pyplot are heavy (~0.8 s) and a run draws only at its end: imported then, Agg first
    import matplotlib

    matplotlib.use("Agg")  # files only, no screen needed
    import matplotlib.pyplot as plt

    return plt


def read_metrics(path) -> dict[str, list[float]]:
    """``metrics.csv`` as columns of floats (a column's empty cells, from older rows, are skipped)."""
    with Path(path).open() as f:
        rows = list(csv.DictReader(f))
    columns = dict.fromkeys(k for r in rows for k in r)
    return {k: [float(r[k]) if r.get(k) not in (None, "") else float("nan") for r in rows] for k in columns}


def smooth(values: list[float], window: int) -> list[float]:
    """Trailing moving average over ``window`` values (fewer at the start)."""
    out, total = [], 0.0
    for i, v in enumerate(values):
        total += v - (values[i - window] if i >= window else 0.0)
        out.append(total / min(i + 1, window))
    return out


def window_means(values: list[float], window: int) -> list[float]:
    """Means of consecutive, non-overlapping ``window``-long chunks (the last may be shorter)."""
    return [sum(values[i:i + window]) / len(values[i:i + window]) for i in range(0, len(values), window)]


def learning_curve(run_dir, out=None) -> Path:
    """Writes ``run_dir``'s learning curve PNG (default ``run_dir/learning_curve.png``); returns its path."""
    run_dir = Path(run_dir)
    m = read_metrics(run_dir / "metrics.csv")
    out = Path(out) if out else run_dir / "learning_curve.png"
    window = max(1, len(m["iteration"]) // 20)
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), sharey=True)
    for ax, x, xlabel in ((axes[0], m["iteration"], "meta-iteration"), (axes[1], m["wall_time"], "wall time (s)")):
        for name, label in CURVES:
            if name in m:  # rows of an older run resumed by this version lack pre_success: skipped
                xs, ys = zip(*[(a, b) for a, b in zip(x, m[name]) if math.isfinite(b)])
                line, = ax.plot(xs, smooth(list(ys), window), label=label)
                ax.plot(xs, ys, color=line.get_color(), alpha=0.2, linewidth=0.8)
        ax.set_xlabel(xlabel)
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("meta-train success")
    axes[0].legend(fontsize=8, loc="upper left")
    name = "/".join(run_dir.resolve().parts[-3:])
    fig.suptitle(f"{name}: meta-training success (moving average of {window}, raw faint)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def table_bars(payload: dict, out, title: str | None = None) -> Path:
    """A bar chart of a paper table (``results/NAME.json``): per family, each row's mean success (ours,
    with its pooled 95% interval) beside the paper's (where the paper has one); rows not measured yet
    (``measured`` false) are left out."""
    rows = [r for r in payload["rows"] if r.get("measured", True)]
    title = title or payload.get("title", Path(out).stem)
    families = list(dict.fromkeys(r["family"] for r in rows))
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(families), figsize=(4.8 * len(families), 3.8), squeeze=False)
    for ax, family in zip(axes[0], families):
        rs = [r for r in rows if r["family"] == family]
        xs = range(len(rs))
        ours = [100 * r["mean"] for r in rs]
        err = [[o - 100 * r["pooled_ci95"][0] for o, r in zip(ours, rs)],
               [100 * r["pooled_ci95"][1] - o for o, r in zip(ours, rs)]]
        paper = [(x - 0.2, r["paper"]) for x, r in zip(xs, rs) if isinstance(r["paper"], (int, float))]
        if paper:
            ax.bar(*zip(*paper), 0.4, label="paper", color="0.75")
        ax.bar([x + 0.2 for x in xs], ours, 0.4, yerr=err, capsize=3, label="ours (95% CI)", color="tab:blue")
        labels = [r.get("key", r["method"]) + ("*" if r.get("stale") else "") for r in rs]
        ax.set_xticks(list(xs), labels, rotation=30, ha="right", fontsize=8)
        ax.set_ylim(0, 105)
        ax.set_title(f"{title}\n{family}", fontsize=9)
        ax.set_ylabel("held-out success (%)")
    axes[0][0].legend(fontsize=8)
    stale = any(r.get("stale") for r in rows)  # experiments.table's marks: the markdown gives each reason
    if stale:
        fig.text(0.01, 0.01, "* may not stand for the row's current definition (see the table's notes)", fontsize=7)
    fig.tight_layout(rect=(0, 0.05 if stale else 0, 1, 1))
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return Path(out)


def column_summary(metrics: dict[str, list[float]], column: str, first: int, last: int) -> dict[str, float]:
    """``column`` over iterations ``first``..``last`` of a run's metrics (``read_metrics``): its total,
    median, first value, least and largest (e.g. ``iteration_s``: a stretch's wall time, its median
    iteration and the first, with its compile)."""
    if column not in metrics:
        raise SystemExit(f"error: no column {column!r} in metrics.csv (columns: {', '.join(metrics)})")
    values = [v for i, v in zip(metrics["iteration"], metrics[column]) if first <= i <= last]
    if not values:
        raise SystemExit(f"error: no iteration in {first}..{last}")
    return {"total": sum(values), "median": statistics.median(values), "first": values[0],
            "min": min(values), "max": max(values)}


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dirs", nargs="*", type=Path, help="run directories: write each one's learning_curve.png")
    p.add_argument("--table", "--table1", dest="table", type=Path, default=None, metavar="JSON",
                   help="write a paper table's bar chart beside its JSON (results/table1.json -> results/table1.png)")
    p.add_argument("--window-means", type=int, default=None, metavar="N",
                   help="print each run's mean train_success per N iterations instead of drawing its curve")
    p.add_argument("--summary", nargs=3, default=None, metavar=("COLUMN", "FIRST", "LAST"),
                   help="print each run's COLUMN of metrics.csv over iterations FIRST..LAST (total, median, "
                        "first, min, max) instead of drawing its curve, e.g. iteration_s 1 600")
    args = p.parse_args(argv)
    for d in args.run_dirs:
        if args.summary:
            column, first, last = args.summary
            stats = column_summary(read_metrics(d / "metrics.csv"), column, int(first), int(last))
            print(d, column, f"{first}-{last}", " ".join(f"{k} {v:.4g}" for k, v in stats.items()))
        elif args.window_means:
            means = window_means(read_metrics(d / "metrics.csv")["train_success"], args.window_means)
            print(d, " ".join(f"{i * args.window_means}:{m:.3f}" for i, m in enumerate(means)))
        else:
            print(learning_curve(d))
    if args.table:
        print(table_bars(json.loads(args.table.read_text()), args.table.with_suffix(".png")))


if __name__ == "__main__":
    main()
