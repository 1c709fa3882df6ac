"""A cell's bookkeeping: the fingerprint of its definition and the record of where and how long its seeds
trained (``train.json`` beside their run dirs), shared by ``experiments.seeds`` and the tables."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

from experiments.common import device, seed_dirs, train_method
from leafjax.config import canonical_json, identity, to_dict
from leafjax.plots import read_metrics

TRAIN_RECORD = "train.json"  # beside a cell's seed run dirs: the training's device and wall time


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
