"""A test-time sweep over a flaw parameter: LeaF meta-trained once, BC from scratch at each point.

Each point is a dataset with the same tasks (same dataset seed and size) and a different flaw, so
the held-out fold holds the same held-out tasks at every point.
"""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

from experiments.common import RESULTS, aggregate, device, evaluate_seeds, train_method, with_method, write
from leafjax import progress
from leafjax.config import DataConfig
from leafjax.dataset import ensure_dataset
from leafjax.presets import PRESETS, get_preset
from tasks.registry import make


def run_sweep(name: str, preset: str, points: list[tuple[float, DataConfig]], xlabel: str, seeds, episodes: int,
              leaf_method: str = "leaf-metric", iterations: int | None = None, out: Path | None = None) -> dict:
    base = get_preset(preset, iterations=iterations)
    family = make(base.data.family)
    runs = RESULTS / "runs" / preset  # shared by the sweeps of one preset: the second resumes, not retrains
    quiet = progress.is_quiet()
    leaf_dirs, leaf_wall = train_method(with_method(base, leaf_method), seeds, runs / leaf_method, quiet=quiet)
    bc_dirs, _ = train_method(with_method(base, "bc-few"), seeds, runs / "bc-few", quiet=quiet)
    rows = []
    bar = progress.bar(points, desc=name, unit="point")
    for x, data in bar:
        path = ensure_dataset(family, data, base.data_dir)
        for method, dirs in ((leaf_method, leaf_dirs), ("bc-few", bc_dirs)):
            agg = aggregate(evaluate_seeds(dirs, episodes, demos_path=str(path)))
            rows.append({"x": x, "method": method, **agg})
            bar.write(f"{name} {xlabel}={x:g} {method}: {agg['mean']:.3f} {agg['pooled_ci95']}")
    payload = {"device": device(), "preset": preset, "seeds": list(seeds), "episodes_per_seed": episodes,
               "leaf_train_wall_s": round(leaf_wall, 1), "xlabel": xlabel, "rows": rows}
    write_sweep(name, payload, out)
    return payload


def write_sweep(name: str, payload: dict, root: Path | None = None) -> None:
    """A sweep's ``NAME.csv``, ``.json``, ``.md`` and ``.png`` under ``root`` (``results/``)."""
    root = RESULTS if root is None else root
    root.mkdir(parents=True, exist_ok=True)
    rows, xlabel = payload["rows"], payload["xlabel"]
    with (root / f"{name}.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow([xlabel, "method", "success_mean", "pooled_ci95_lo", "pooled_ci95_hi", "per_seed"])
        for r in rows:
            w.writerow([r["x"], r["method"], f"{r['mean']:.4f}", *r["pooled_ci95"],
                        " ".join(f"{v:.3f}" for v in r["per_seed"])])
    plot(name, rows, xlabel, f"{payload['preset']}: LeaF meta-trained once vs BC from scratch", root)
    lines = [f"# {name}", "", f"{xlabel} | method | success (mean of {len(payload['seeds'])} seeds) | pooled 95% CI",
             "---|---|---|---"]
    lines += [f"{r['x']:g} | {r['method']} | {r['mean']:.3f} | {r['pooled_ci95']}" for r in rows]
    write(name, payload, "\n".join(lines) + "\n", root=root)


def plot(name: str, rows: list[dict], xlabel: str, title: str, root: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    for method in dict.fromkeys(r["method"] for r in rows):
        rs = [r for r in rows if r["method"] == method]
        xs = [r["x"] for r in rs]
        ax.plot(xs, [r["mean"] for r in rs], marker="o", label=method)
        ax.fill_between(xs, [r["pooled_ci95"][0] for r in rs], [r["pooled_ci95"][1] for r in rs], alpha=0.2)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("held-out success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(title, fontsize=9)
    ax.legend()
    fig.tight_layout()
    fig.savefig(root / f"{name}.png", dpi=120)


def data_points(preset: str, **sweep) -> list[tuple[float, DataConfig]]:
    """One DataConfig per value of the single swept field, e.g. ``bias=[0, 0.05]``."""
    ((field, values),) = sweep.items()
    data = get_preset(preset).data
    flaw = {"bias": "biased", "steps_left": "truncated"}[field]
    return [(v, dataclasses.replace(data, flaw=flaw, **{field: v})) for v in values]


def sweep_main(name: str, preset: str, field: str, values: list, xlabel: str, doc: str) -> None:
    """The command line shared by the sweep figures."""
    import argparse

    p = argparse.ArgumentParser(description=doc)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--iterations", type=int, default=None, help="override the preset's (smoke tests only)")
    p.add_argument("--points", type=float, nargs="+", default=None,
                   help=f"only these of the figure's points {values} (to add to a run: experiments.pool --merge)")
    p.add_argument("--out", type=Path, default=None, help="write NAME.* here instead of results/ (run dirs stay there)")
    p.add_argument("--preset", default=preset, choices=sorted(PRESETS),
                   help=f"meta-train and record the points from this preset (default {preset}; another one's "
                        f"figure is NAME_PRESET.*, its run dirs under results/runs/PRESET)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    args = p.parse_args()
    progress.set_quiet(args.quiet)
    points = values if args.points is None else [v for v in values if v in args.points]
    if args.points is not None and len(points) < len(set(args.points)):
        p.error(f"--points: the figure's points are {values}")
    out_name = name if args.preset == preset else f"{name}_{args.preset}"
    run_sweep(out_name, args.preset, data_points(args.preset, **{field: points}), xlabel, args.seeds, args.episodes,
              iterations=args.iterations, out=args.out)
