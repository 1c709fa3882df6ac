"""Minari and robomimic demos in (``convert --from``), Minari out (``--to``): round trips that give back the
same dataset (and the same evaluation), and malformed inputs that exit 2 naming file, episode and field."""

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("h5py", reason="the interop extra (pip install -e '.[interop]') is not installed")

from clitools import ROOT, error_lines, last_json, run_in_process, run_process  # noqa: E402
from hdf5_writers import ROBOMIMIC_FLAGS, dataset_episodes, write_minari, write_robomimic  # noqa: E402

import eval as eval_cli  # noqa: E402
from leafjax import convert as convert_cli  # noqa: E402
from leafjax.dataset import N_FOLDS  # noqa: E402
from tasks.registry import make  # noqa: E402

CHECKPOINT = ROOT / "checkpoints/point_nav-biased/seed100"


@pytest.fixture(scope="module")
def point_nav():
    return make("point_nav")


@pytest.fixture(scope="module")
def episodes(tiny_data_dir, point_nav):
    """The tiny preset's dataset (50 tasks x 4 demos) as plain episodes."""
    (dataset,) = Path(tiny_data_dir).iterdir()
    return dataset, dataset_episodes(dataset, point_nav)


def convert(argv, capsys) -> tuple[int, str, str]:
    return run_in_process(convert_cli.main, [*argv, "--quiet"], capsys)


def assert_same_demos(original: Path, converted: Path) -> None:
    """Every fold holds the same tasks, demos, masks and successes (converted data carry no perfect demos)."""
    for k in range(N_FOLDS):
        with np.load(original / f"fold_{k}.npz") as a, np.load(converted / f"fold_{k}.npz") as b:
            for key in (f for f in a.files if not f.startswith("perfect.")):
                np.testing.assert_array_equal(a[key], b[key], err_msg=f"fold {k} {key}")


def test_exports_to_minari_and_converts_back(tmp_path, episodes, capsys):
    minari = pytest.importorskip("minari")
    dataset, eps = episodes
    code, out, err = convert(["--to", "minari", dataset, tmp_path / "shared"], capsys)
    assert code == 0, err
    assert last_json(out)["episodes"] == len(eps) == 200
    loaded = minari.MinariDataset(tmp_path / "shared" / "data")  # the package reads what we wrote
    first = next(loaded.iterate_episodes())
    assert loaded.total_episodes == 200 and first.observations.shape == (51, 12) and first.actions.shape == (50, 2)
    code, out, err = convert(["--from", "minari", tmp_path / "shared", tmp_path / "back", "--family", "point_nav",
                              "--flaw", "biased"], capsys)
    assert code == 0, err
    assert last_json(out)["n_tasks"] == 50
    assert_same_demos(dataset, tmp_path / "back")


def test_converts_the_test_writers_minari_folder_by_the_real_command(tmp_path, episodes):
    dataset, eps = episodes
    src = write_minari(tmp_path / "minari", eps)
    r = run_process("-m", "leafjax.convert", "--from", "minari", src, tmp_path / "ds", "--family", "point_nav",
                    "--quiet")
    assert r.returncode == 0, r.stderr
    assert last_json(r.stdout)["n_demos"] == 4
    assert_same_demos(dataset, tmp_path / "ds")


def test_converts_robomimic_with_flags_or_a_mapping_file(tmp_path, episodes, capsys):
    dataset, eps = episodes
    src = write_robomimic(tmp_path / "demos.hdf5", eps)
    code, _, err = convert(["--from", "robomimic", src, tmp_path / "by_flags", "--family", "point_nav",
                            *ROBOMIMIC_FLAGS], capsys)
    assert code == 0, err
    assert_same_demos(dataset, tmp_path / "by_flags")
    mapping = tmp_path / "mapping.toml"
    mapping.write_text('obs_keys = ["state", "targets"]\nsuccess = "@success"\n'
                       '[task]\ngoal_idx = "@goal"\ntargets = "@targets"\n')
    code, _, err = convert(["--from", "robomimic", src, tmp_path / "by_file", "--family", "point_nav",
                            "--mapping", mapping], capsys)
    assert code == 0, err
    assert_same_demos(dataset, tmp_path / "by_file")


def _set(path: str, value):
    """An edit that replaces (or adds) ``path`` of an episode's group: ``@name`` an attribute."""
    def edit(_, group):
        if path.startswith("@"):
            group.attrs[path[1:]] = value
            return
        if path in group:
            del group[path]
        group[path] = value
    return edit


def _drop(path: str):
    def edit(_, group):
        if path.startswith("@"):
            del group.attrs[path[1:]]
        else:
            del group[path]
    return edit


def _nan(path: str):
    def edit(_, group):
        x = group[path][()].astype(np.float32)
        x[3] = np.nan
        del group[path]
        group[path] = x
    return edit


def _only(episode: str, edit):
    return lambda name, group: edit(name, group) if name == episode else None


MINARI_CASES = {
    "missing actions": (_drop("actions"), "actions", "missing"),
    "obs size 11": (_set("observations", np.zeros((51, 11), np.float32)), "observations", "shape"),
    "NaN in actions": (_nan("actions"), "actions", "NaN"),
    "int observations": (_set("observations", np.zeros((51, 12), np.int64)), "observations", "dtype"),
    "too long for the horizon": (lambda n, g: (_set("observations", np.zeros((61, 12), np.float32))(n, g),
                                               _set("actions", np.zeros((60, 2), np.float32))(n, g)),
                                 "observations", "1 <= t <= 50"),
    "missing task field": (_drop("infos/task/goal_idx"), "infos/task/goal_idx", "missing"),
    "no final observation": (_set("observations", np.zeros((50, 12), np.float32)), "observations", "51 rows"),
    "task varies": (_set("infos/task/goal_idx", np.arange(51) % 2), "infos/task/goal_idx", "varies"),
    "float goal index": (_set("infos/task/goal_idx", np.zeros(51, np.float32)), "infos/task/goal_idx", "dtype"),
    "actions outside the box": (_set("actions", np.full((50, 2), 2.0, np.float32)), "actions", "action box"),
}


@pytest.mark.parametrize("case", MINARI_CASES)
def test_a_bad_minari_episode_exits_2_naming_file_episode_and_field(tmp_path, episodes, capsys, case):
    edit, field, why = MINARI_CASES[case]
    src = write_minari(tmp_path / "minari", episodes[1][:24], _only("episode_7", edit))
    code, _, err = convert(["--from", "minari", src, tmp_path / "ds", "--family", "point_nav"], capsys)
    (line,) = error_lines(err)
    assert code == 2 and "main_data.hdf5: episode 'episode_7': field " in line and f"'{field}'" in line, line
    assert why in line, line
    assert not (tmp_path / "ds").exists() and list(tmp_path.iterdir()) == [tmp_path / "minari"]


ROBOMIMIC_CASES = {
    "missing obs key": (_drop("obs/targets"), "obs/targets", "missing"),
    "obs size 7": (_set("obs/targets", np.zeros((50, 7), np.float32)), "obs/state,obs/targets", "shape"),
    "NaN in obs": (_nan("obs/state"), "obs/state,obs/targets", "NaN"),
    "missing goal attribute": (_drop("@goal"), "@goal", "missing"),
    "targets of the wrong shape": (_set("@targets", np.zeros((3, 2), np.float32)), "@targets", "shape"),
    "string actions": (_set("actions", np.array([b"a"] * 50)), "actions", "shape"),
}
GAP = np.r_[np.ones(10, bool), np.zeros(5, bool), np.ones(35, bool)]


@pytest.mark.parametrize("case", ROBOMIMIC_CASES)
def test_a_bad_robomimic_demo_exits_2_naming_file_episode_and_field(tmp_path, episodes, capsys, case):
    edit, field, why = ROBOMIMIC_CASES[case]
    src = write_robomimic(tmp_path / "demos.hdf5", episodes[1][:24], _only("demo_5", edit))
    code, _, err = convert(["--from", "robomimic", src, tmp_path / "ds", "--family", "point_nav", *ROBOMIMIC_FLAGS],
                           capsys)
    (line,) = error_lines(err)
    assert code == 2 and "demos.hdf5: episode 'demo_5': field " in line and f"'{field}'" in line, line
    assert why in line, line
    assert not (tmp_path / "ds").exists()


def test_a_mask_with_a_gap_exits_2(tmp_path, episodes, capsys):
    valid = lambda name, group: group.create_dataset("valid", data=GAP if name == "demo_5" else np.ones(50, bool))
    src = write_robomimic(tmp_path / "demos.hdf5", episodes[1][:24], valid)
    code, _, err = convert(["--from", "robomimic", src, tmp_path / "ds", "--family", "point_nav", *ROBOMIMIC_FLAGS,
                            "--mask-field", "valid"], capsys)
    (line,) = error_lines(err)
    assert code == 2 and "demos.hdf5: episode 'demo_5': field 'valid': valid steps must be a prefix" in line, line
    assert not (tmp_path / "ds").exists()


def test_empty_and_unreadable_sources_exit_2(tmp_path, episodes, capsys):
    cases = {
        "no episodes": (["--from", "minari", write_minari(tmp_path / "empty", [])], "field 'episodes'"),
        "not a Minari folder": (["--from", "minari", tmp_path], "field 'metadata.json': missing"),
        "not HDF5": (["--from", "robomimic", tmp_path / "empty" / "data" / "metadata.json"], "field 'file'"),
        "no data group": (["--from", "robomimic", tmp_path / "empty" / "data" / "main_data.hdf5"], "field 'data'"),
        "unknown task field": (["--from", "robomimic", tmp_path / "x.hdf5", "--task-field", "goal=@g"], "'goal'"),
        "a mapping for npz": (["--from", "npz", tmp_path, "--obs-keys", "a"], "for --from minari or robomimic"),
    }
    for name, (argv, message) in cases.items():
        src = [*argv[:3]]
        code, _, err = convert([*src, tmp_path / "ds", "--family", "point_nav", *argv[3:]], capsys)
        lines = error_lines(err)
        assert code == 2 and len(lines) == 1 and message in lines[0], (name, err)
        assert not (tmp_path / "ds").exists(), name


@pytest.mark.slow
def test_converted_demos_evaluate_as_the_original(tmp_path, biased_demos_100, point_nav, capsys):
    """The shipped point_nav checkpoint (about 198/200 on its own demos) adapted on demos that went to
    Minari (the exporter) and robomimic (the test's writer) and back: the same successes, episode for episode."""
    pytest.importorskip("minari")
    code, _, err = convert(["--to", "minari", biased_demos_100, tmp_path / "minari"], capsys)
    assert code == 0, err
    write_robomimic(tmp_path / "demos.hdf5", dataset_episodes(biased_demos_100, point_nav))
    for source, src, flags in (("minari", tmp_path / "minari", []),
                               ("robomimic", tmp_path / "demos.hdf5", ROBOMIMIC_FLAGS)):
        code, _, err = convert(["--from", source, src, tmp_path / f"from_{source}", "--family", "point_nav",
                                "--flaw", "biased", *flags], capsys)
        assert code == 0, err
    results = {}
    for name in ("original", "from_minari", "from_robomimic"):
        path = biased_demos_100 if name == "original" else tmp_path / name
        code, stdout, err = run_in_process(eval_cli.main, [CHECKPOINT, "--demos", path, "--episodes", "60", "--quiet"],
                                           capsys)
        assert code == 0, err
        results[name] = last_json(stdout)["successes"]
    assert results["original"] >= 54, results  # the checkpoint succeeds, so the comparison means something
    assert abs(results["from_minari"] - results["original"]) <= 3, results  # the bar
    assert results["from_minari"] == results["from_robomimic"] == results["original"], results  # same data
