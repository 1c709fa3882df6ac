"""Ships trained runs with the repo: their parameters only, and a manifest to check them by.

    python -m experiments.ship --preset door-gesture   # results/runs/recipes/P/seedS -> checkpoints/P/seedS
    python -m experiments.ship SRC DEST                # any folder of seed* run dirs, or one run dir
    python -m experiments.ship --verify                # every file against checkpoints/MANIFEST.json
    python -m experiments.ship --recount [CELL ...]    # each seed evaluated again against its shipped count

A shipped run dir holds config.json, metrics.csv, learning_curve.png and ``params/``: theta, alpha and
phi of the checkpoint eval.py would use, and its iteration (no optimiser state, so it evaluates exactly
like the original but cannot be resumed).  ``--preset`` ships the seeds that ``results/seeds/P.json``
scored and records each in ``checkpoints/MANIFEST.json`` with its cell, seed, held-out count and the
sha256 of every file.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

from leafjax import checkpoint, plots
from leafjax.evaluate import evaluate_runs_at_steps, learner_for
from leafjax.runs import latest_params

CHECKPOINTS = Path("checkpoints")
MANIFEST = "MANIFEST.json"
RUNS = Path("results/runs/recipes")
SEEDS = Path("results/seeds")


def ship_run(src: Path, dest: Path) -> int:
    """Copies run ``src`` into ``dest`` (replaced), its parameters only; returns their iteration."""
    cfg = checkpoint.read_config(src)
    params, step = latest_params(learner_for(cfg), src, cfg)
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    for name in ("config.json", "metrics.csv"):
        if (src / name).exists():
            shutil.copy2(src / name, dest / name)
    checkpoint.save_params(dest, params, step)
    if (dest / "metrics.csv").exists():
        plots.learning_curve(dest)
    return step


def file_hashes(run_dir: Path) -> dict[str, str]:
    """``{path relative to run_dir: sha256}`` of every file in a shipped run dir."""
    return {name: rec["sha256"] for name, rec in checkpoint.file_record(run_dir).items()}


def read_manifest(root: Path) -> dict:
    path = root / MANIFEST
    return json.loads(path.read_text()) if path.exists() else {"runs": {}}


def write_manifest(root: Path, manifest: dict) -> None:
    manifest = {"runs": dict(sorted(manifest["runs"].items()))}
    (root / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")


def ship_preset(preset: str, runs: Path = RUNS, seeds: Path = SEEDS, root: Path = CHECKPOINTS) -> list[str]:
    """Ships every seed that ``seeds/P.json`` scored from ``runs/P/seedS`` to ``root/P/seedS`` and records
    each in the manifest; the shipped iteration must be the one scored."""
    result = json.loads((seeds / f"{preset}.json").read_text())
    manifest = read_manifest(root)
    shipped = []
    for s in result["seeds"]:
        name = f"{preset}/seed{s['seed']}"
        step = ship_run(runs / name, root / name)
        if step != s["checkpoint_iteration"]:
            raise SystemExit(f"{runs / name}: its newest checkpoint is iteration {step}, "
                             f"{seeds / f'{preset}.json'} scored {s['checkpoint_iteration']}")
        manifest["runs"][name] = {
            "cell": preset, "seed": s["seed"], "fold": result["fold"], "episodes": s["episodes"],
            "successes": s["successes"], "control_successes": s["control"]["successes"],
            "checkpoint_iteration": step, "config_fingerprint": result["config_fingerprint"],
            "files": file_hashes(root / name),
        }
        shipped.append(name)
    write_manifest(root, manifest)
    return shipped


def verify(root: Path = CHECKPOINTS) -> list[str]:
    """What does not match the manifest: a listed file missing or altered, a file or run dir not listed."""
    runs = read_manifest(root)["runs"]
    problems = []
    for name, entry in runs.items():
        have = file_hashes(root / name) if (root / name).is_dir() else {}
        for f, sha in entry["files"].items():
            if f not in have:
                problems.append(f"{root / name / f}: missing")
            elif have[f] != sha:
                problems.append(f"{root / name / f}: sha256 differs from the manifest")
        problems += [f"{root / name / f}: not in the manifest" for f in sorted(set(have) - set(entry["files"]))]
    listed = {root / name for name in runs}
    problems += [f"{d.parent}: a run dir not in the manifest" for d in sorted(root.glob("**/config.json"))
                 if d.parent not in listed]
    return problems


TOLERANCE = 3  # episodes: a shipped seed evaluated again (another machine, say) must give its count within this


def recount(cells: list[str] | None = None, root: Path = CHECKPOINTS) -> list[dict]:
    """Each shipped seed (of ``cells``, or all) evaluated again as its count was made: its fold, its
    episodes, adapted and with no inner step, one program per cell; each row with the manifest's counts."""
    runs = read_manifest(root)["runs"]
    by_cell: dict[str, list[str]] = {}
    for name, entry in runs.items():
        if cells is None or entry["cell"] in cells:
            by_cell.setdefault(entry["cell"], []).append(name)
    rows = []
    for cell, names in by_cell.items():
        first = runs[names[0]]
        adapted, control = evaluate_runs_at_steps([root / n for n in names], [None, 0], fold=first["fold"],
                                                  episodes=first["episodes"], log=lambda *_: None)
        for name, a, c in zip(names, adapted, control):
            entry = runs[name]
            rows.append({"run": name, "successes": a["successes"], "shipped": entry["successes"],
                         "control": c["successes"], "shipped_control": entry["control_successes"],
                         "within": abs(a["successes"] - entry["successes"]) <= TOLERANCE
                         and abs(c["successes"] - entry["control_successes"]) <= TOLERANCE})
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m experiments.ship", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("src", type=Path, nargs="?", help="a folder of seed* run dirs (a table's cell), or one run dir")
    p.add_argument("dest", type=Path, nargs="?")
    p.add_argument("--preset", help="ship the seeds results/seeds/P.json scored, into checkpoints/P/")
    p.add_argument("--verify", action="store_true", help="check checkpoints/ against its MANIFEST.json")
    p.add_argument("--recount", nargs="*", metavar="CELL", help="evaluate the shipped seeds (of these cells, or all) "
                   f"again and compare with the manifest's counts (within {TOLERANCE} episodes)")
    args = p.parse_args(argv)
    if args.recount is not None:
        rows = recount(args.recount or None)
        for r in rows:
            print(f"{r['run']}: {r['successes']} (shipped {r['shipped']}), theta alone {r['control']} "
                  f"(shipped {r['shipped_control']}){'' if r['within'] else '  <- off by more than ' + str(TOLERANCE)}")
        return 0 if all(r["within"] for r in rows) else 1
    if args.verify:
        problems = verify()
        print("\n".join(problems) or f"{len(read_manifest(CHECKPOINTS)['runs'])} run dirs match {CHECKPOINTS / MANIFEST}")
        return 1 if problems else 0
    if args.preset:
        for name in ship_preset(args.preset):
            print(f"shipped {CHECKPOINTS / name}")
        return 0
    if not (args.src and args.dest):
        p.error("give SRC DEST, --preset P or --verify")
    runs = sorted(args.src.glob("seed*")) or [args.src]
    for run in runs:
        dest = args.dest / run.name if run != args.src else args.dest
        print(f"{run} -> {dest} (iteration {ship_run(run, dest)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
