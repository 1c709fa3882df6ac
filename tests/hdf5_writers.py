"""The tests' own writers of Minari and robomimic files (h5py, nothing downloaded), and a leafjax dataset's
demos as plain episodes to feed them.

An episode here is a dict: ``obs`` [t, obs], ``actions`` [t, act], ``success`` (bool) and ``task`` (field ->
array); the writers lay it out as each tool does (docs/demos.md), with ``edit(name, group)`` called on each
episode's HDF5 group after it is written, so a test can damage one field of one episode.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import h5py
import numpy as np

from leafjax.dataset import N_FOLDS, load_folds

Edit = Callable[[str, h5py.Group], None]


def dataset_episodes(path: Path, family) -> list[dict]:
    """A leafjax dataset's demos in task order, each task's demos in a row, with their valid steps only."""
    demo_set = load_folds(path, range(N_FOLDS), family)
    fields = list(vars(demo_set.task))
    episodes = []
    for i in np.argsort(np.asarray(demo_set.task_id)):
        for k in range(demo_set.demos.mask.shape[1]):
            t = int(np.asarray(demo_set.demos.mask[i, k]).sum())
            episodes.append({"obs": np.asarray(demo_set.demos.obs[i, k, :t]),
                             "actions": np.asarray(demo_set.demos.actions[i, k, :t]),
                             "success": bool(demo_set.success[i, k]),
                             "task": {f: np.asarray(getattr(demo_set.task, f)[i]) for f in fields}})
    return episodes


def per_step(x: np.ndarray, rows: int) -> np.ndarray:
    return np.broadcast_to(x, (rows, *np.shape(x)))


def write_minari(folder: Path, episodes: list[dict], edit: Edit | None = None) -> Path:
    """A Minari dataset folder ``folder/data/{main_data.hdf5, metadata.json}``: ``episode_<i>`` groups with
    ``observations`` [t + 1, obs] (the last repeated), ``actions``, ``rewards``, ``terminations``,
    ``truncations`` and ``infos/task/<field>``, ``infos/success`` once per observation."""
    data = Path(folder) / "data"
    data.mkdir(parents=True)
    with h5py.File(data / "main_data.hdf5", "w") as h5:
        for i, ep in enumerate(episodes):
            g = h5.create_group(f"episode_{i}")
            t = len(ep["actions"])
            g.attrs["id"], g.attrs["total_steps"] = i, t
            g["observations"] = np.concatenate([ep["obs"], ep["obs"][-1:]])
            g["actions"] = ep["actions"]
            g["rewards"] = np.zeros(t, np.float32)
            g["terminations"] = np.zeros(t, bool)
            g["truncations"] = np.arange(t) == t - 1
            for field, value in ep["task"].items():
                g[f"infos/task/{field}"] = per_step(value, t + 1)
            g["infos/success"] = np.arange(t + 1) == t if ep["success"] else np.zeros(t + 1, bool)
            if edit:
                edit(f"episode_{i}", g)
    steps = sum(len(ep["actions"]) for ep in episodes)
    (data / "metadata.json").write_text(json.dumps({"dataset_id": "test/writer-v0", "data_format": "hdf5",
                                                    "total_episodes": len(episodes), "total_steps": steps}))
    return Path(folder)


OBS_SPLIT = 4  # the robomimic writer stores point_nav's observation as two keys: state [:4], targets [4:]


def write_robomimic(file: Path, episodes: list[dict], edit: Edit | None = None) -> Path:
    """A robomimic file: ``data/demo_<i>`` groups with ``obs/state`` and ``obs/targets`` (the observation
    split at ``OBS_SPLIT``), ``actions``, ``rewards``, ``dones``, the attribute ``num_samples``, and the task as
    the attributes ``goal`` (the goal index) and ``targets``."""
    with h5py.File(file, "w") as h5:
        root = h5.create_group("data")
        root.attrs["env_args"] = json.dumps({"env_name": "test"})
        for i, ep in enumerate(episodes):
            g = root.create_group(f"demo_{i}")
            t = len(ep["actions"])
            g.attrs["num_samples"] = t
            g["obs/state"], g["obs/targets"] = ep["obs"][:, :OBS_SPLIT], ep["obs"][:, OBS_SPLIT:]
            g["actions"] = ep["actions"]
            g["rewards"] = np.zeros(t, np.float32)
            g["dones"] = np.arange(t) == t - 1
            g.attrs["goal"] = ep["task"]["goal_idx"]
            g.attrs["targets"] = ep["task"]["targets"]
            g.attrs["success"] = ep["success"]
            if edit:
                edit(f"demo_{i}", g)
    return Path(file)


# how the robomimic writer's fields map to point_nav's, as convert's flags
ROBOMIMIC_FLAGS = ["--obs-keys", "state,targets", "--task-field", "goal_idx=@goal", "--task-field", "targets=@targets",
                   "--success-field", "@success"]
