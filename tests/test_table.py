"""The paper-table runner (experiments/table.py): train on one machine, evaluate on another."""

import dataclasses
import hashlib
import json
import sys
from pathlib import Path

import pytest

from experiments import common, ship, table
from experiments.table import Row, Table
from leafjax import checkpoint
from leafjax.config import Config, to_dict
from leafjax.evaluate import evaluate_runs
from leafjax.presets import get_preset

TINY = Table(
    name="tinytable",
    title="tiny table",
    presets={"point_nav": "tiny"},
    rows=[Row("LeaF, L2 loss", "leaf-l2", {"point_nav": 100}), Row("scratch (few-shot)", "bc-few", {"point_nav": 0})],
)


def run_table(monkeypatch, *args: str) -> None:
    monkeypatch.setattr(sys, "argv", ["table", "--seeds", "0", "1", "--episodes", "8", "--quiet", *args])
    table.main(TINY, "tiny table")


@pytest.fixture
def results_dir(tmp_path, monkeypatch, tiny_data_dir):
    monkeypatch.chdir(tmp_path)  # the preset's data/ and results/ are relative
    (tmp_path / "data").symlink_to(tiny_data_dir)  # the tiny preset's dataset, already recorded
    results = tmp_path / "results"
    monkeypatch.setattr(table, "RESULTS", results)
    monkeypatch.setattr(common, "RESULTS", results)
    return results


@pytest.mark.slow
def test_train_then_eval_stages(results_dir, monkeypatch):
    run_table(monkeypatch, "--stage", "train")
    cell = results_dir / "runs" / "tinytable" / "point_nav" / "leaf-l2"
    record = json.loads((cell / "train.json").read_text())
    assert record["seeds"] == [0, 1] and record["devices"] == [common.device()]
    assert not (results_dir / "tinytable.md").exists()  # training alone writes no table
    for seed in (0, 1):
        assert (cell / f"seed{seed}" / "checkpoints" / "3").is_dir()

    run_table(monkeypatch, "--stage", "eval")
    payload = json.loads((results_dir / "tinytable.json").read_text())
    rows = {r["key"]: r for r in payload["rows"]}
    leaf = rows["leaf-l2"]
    assert leaf["checkpoint_iterations"] == [3] and leaf["iterations"] == 3
    assert leaf["train_wall_s"] > 0  # metrics.csv's last wall time, compile included
    assert leaf["seeds"] == 2 and leaf["episodes_per_seed"] == 8
    assert rows["bc-few"]["iterations"] is None and leaf["policy"] == "mlp"
    md = (results_dir / "tinytable.md").read_text()
    assert "| 3/3 |" in md and "| - |" in md

    # shipped copies (config, metrics, the parameters eval uses, no optimiser state) evaluate exactly like the runs
    assert ship.main([str(cell), str(results_dir / "shipped")]) == 0
    shipped = results_dir / "shipped" / "seed1"
    assert (shipped / "params").is_dir() and not (shipped / "checkpoints").exists()
    again = evaluate_runs([shipped], episodes=8, log=lambda *_: None)[0]
    assert again["success_rate"] == leaf["per_seed"][1] and again["checkpoint_iteration"] == 3


def test_eval_of_an_untrained_cell_says_so(results_dir, monkeypatch):
    with pytest.raises(SystemExit, match="run --stage train first"):
        run_table(monkeypatch, "--stage", "eval", "--rows", "leaf-l2")


def test_seeds_trained_in_separate_calls_add_up(results_dir, monkeypatch):
    for seed in ("1", "0"):
        monkeypatch.setattr(sys, "argv", ["table", "--seeds", seed, "--quiet", "--stage", "train", "--rows", "bc-few"])
        table.main(TINY, "tiny table")
    record = json.loads((results_dir / "runs" / "tinytable" / "point_nav" / "bc-few" / "train.json").read_text())
    assert record["seeds"] == [0, 1] and record["runs"] == [[1], [0]] and record["devices"] == [common.device()]
    monkeypatch.setattr(sys, "argv", ["table", "--seeds", "0", "1", "2", "--quiet", "--stage", "eval", "--rows", "bc-few"])
    with pytest.raises(SystemExit, match=r"seeds \[2\] not trained"):
        table.main(TINY, "tiny table")
    monkeypatch.setattr(sys, "argv", ["table", "--seeds", "0", "1", "--quiet", "--stage", "train", "--rows", "bc-few"])
    with pytest.raises(SystemExit, match=r"overlap the runs \[\[1\], \[0\]\]"):
        table.main(TINY, "tiny table")


def test_train_wall_sums_the_runs_that_trained_the_seeds(tmp_path):
    for seed, walls in ((0, [4.0, 9.5]), (1, [4.0, 9.5]), (2, [2.5])):  # seeds 0 and 1 trained together
        (tmp_path / f"seed{seed}").mkdir()
        rows = "".join(f"{i + 1},{w}\n" for i, w in enumerate(walls))
        (tmp_path / f"seed{seed}" / "metrics.csv").write_text("iteration,wall_time\n" + rows)
    assert table.train_wall(tmp_path, {"seeds": [0, 1, 2], "runs": [[0, 1], [2]]}) == 12.0
    assert table.train_wall(tmp_path, {"seeds": [0, 1, 2]}) == 9.5  # an older record: one vmapped run
    assert table.train_wall(tmp_path / "none", {"seeds": [0], "last_call_wall_s": 3.0}) == 3.0


def test_table_files_list_rows_in_the_tables_order(tmp_path, monkeypatch):
    """A rerun row is appended to the payload; the JSON, like the markdown, lists rows in the table's order."""
    monkeypatch.setattr(table, "RESULTS", tmp_path)
    monkeypatch.setattr(common, "RESULTS", tmp_path)
    cell = {"family": "point_nav", "paper": 0, "method": "", "row": "", "train_wall_s": 1.0, "device": "cpu",
            "mean": 0.5, "per_seed": [0.5], "seeds": 1, "episodes_per_seed": 2, "pooled_ci95": [0.1, 0.9], "seed_ci95": [0.5, 0.5]}
    rows = [{**cell, "key": "bc-few", "method": "bc-few"}, {**cell, "key": "leaf-l2", "method": "leaf-l2"}]
    table.write_table(TINY, {"title": "t", "seeds": [0], "episodes_per_seed": 2, "rows": rows})
    written = json.loads((tmp_path / "tinytable.json").read_text())["rows"]
    assert [r["key"] for r in written] == ["leaf-l2", "bc-few"]
    md = (tmp_path / "tinytable.md").read_text()
    assert md.index("`leaf-l2`") < md.index("`bc-few`")


def test_trained_iterations_column():
    assert table.trained_iterations({"checkpoint_iterations": [400], "iterations": 600}) == "400/600"
    assert table.trained_iterations({"checkpoint_iterations": [390, 400], "iterations": 600}) == "390-400/600"
    assert table.trained_iterations({"checkpoint_iterations": [None], "iterations": None}) == "-"


def test_data_stage_records_the_cells_datasets_and_trains_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # no data/ yet: the stage must record it
    monkeypatch.setattr(table, "RESULTS", tmp_path / "results")
    run_table(monkeypatch, "--stage", "data", "--rows", "leaf-l2")
    folder = Path(capsys.readouterr().out.strip().splitlines()[-1])
    assert folder.parent == Path("data") and (folder / "metadata.json").is_file()
    assert not (tmp_path / "results").exists()  # nothing trained, no table


def test_pick_meta_imitation_row_is_its_100_iterations_and_a_smoke_test_overrides_it():
    """Pick's θ source trained 100 iterations (its LeaF rows start from those); door's the preset's."""
    from experiments.table2 import TABLE2

    row = TABLE2.row("meta-imitation")
    assert table.cell_config(TABLE2, "pick", row, None).iterations == 100
    assert table.cell_config(TABLE2, "door", row, None).iterations == get_preset("door-gesture").iterations
    assert table.cell_config(TABLE2, "pick", row, 3).iterations == 3  # --iterations (smoke tests) over the row's


def test_table2_has_the_papers_rows_and_door_mixed_is_its_preset():
    """One row per row of the paper's Table 2; its mixed-demos cell is the door-mixed preset, unchanged."""
    from experiments.table2 import TABLE2

    assert [r.key for r in TABLE2.rows] == ["bc-few", "bc-many", "meta-imitation", "leaf-l2", "leaf-metric",
                                             "leaf-critic", "leaf-critic+mixed"]
    mixed = table.cell_config(TABLE2, "door", TABLE2.row("leaf-critic+mixed"), None)
    assert mixed == get_preset("door-mixed")
    assert table.cell_config(TABLE2, "door", TABLE2.row("leaf-critic"), None) == get_preset("door-gesture")


def test_a_variant_row_has_its_own_key_run_dir_and_config():
    """A second row of one method (a variant) has its own key, run dir and config over the preset's."""
    assert Row("m", "leaf-critic", {}, flaw="mixed", variant="kl").key == "leaf-critic+mixed+kl"
    more = Row("m", "leaf-l2", {"point_nav": 1}, data={"point_nav": {"n_tasks": 70}}, config={"point_nav": {"ppo_clip": 0.1}},
               variant="t70")
    plain = TINY.row("leaf-l2")
    more_cfg, base_cfg = (table.cell_config(TINY, "point_nav", r, None) for r in (more, plain))
    assert table.config_changes(more_cfg, base_cfg) == ["data.n_tasks", "ppo_clip"]
    assert more_cfg.data.n_tasks == 70 and more_cfg.ppo_clip == 0.1
    assert table.cell_root(TINY, "point_nav", more) != table.cell_root(TINY, "point_nav", plain)


def test_a_kept_row_is_marked_once_its_definition_changes(tmp_path, monkeypatch):
    """An earlier run's cell stands for its row only under the config it was evaluated with."""
    cfg = table.cell_config(TINY, "point_nav", TINY.row("leaf-l2"), None)
    cell = {"family": "point_nav", "key": "leaf-l2", "method": "leaf-l2", "config": table.config_fingerprint(cfg)}
    assert table.staleness(TINY, cell) is None
    assert table.config_fingerprint(dataclasses.replace(cfg, seed=3)) == cell["config"]  # seeds share a definition
    # the hash is of the fields that differ from the defaults: a field at its default is not in it
    full, default = to_dict(dataclasses.replace(cfg, seed=0)), to_dict(Config())
    differ = {k: v for k, v in full.items() if k not in ("data", "version") and v != default[k]}
    differ["data"] = {k: v for k, v in full["data"].items() if v != default["data"][k]}
    assert differ and differ["data"]
    assert cell["config"] == hashlib.sha256(json.dumps(differ, indent=2, sort_keys=True).encode()).hexdigest()[:12]
    assert table.config_fingerprint(dataclasses.replace(cfg, validation_fold=0)) != cell["config"]
    assert table.config_fingerprint(dataclasses.replace(cfg, meta_lr_scales=((2, 0.1),))) != cell["config"]
    slow = dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, expert_speed=0.5))
    assert table.config_fingerprint(slow) != cell["config"]
    direct = dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, expert_gain=10.0))
    assert table.config_fingerprint(direct) != cell["config"]
    kept_bias = dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, bias_seed=5))
    assert table.config_fingerprint(kept_bias) != cell["config"]
    assert "changed" in table.staleness(TINY, cell, iterations=7)  # the cell's config now has 7 iterations
    changed = Table(TINY.name, TINY.title, TINY.presets, [Row("LeaF, L2 loss", "leaf-l2", {"point_nav": 100},
                                                              config={"point_nav": {"inner_lr": 0.5}})])
    assert "changed" in table.staleness(changed, cell)
    assert "not checked" in table.staleness(TINY, {**cell, "config": None})
    assert table.staleness(TINY, {**cell, "key": "leaf-metric"}) == "not a row of the table now"

    monkeypatch.setattr(table, "RESULTS", tmp_path)
    monkeypatch.setattr(common, "RESULTS", tmp_path)
    old = {**cell, "row": "LeaF, L2 loss", "paper": 100, "train_wall_s": 1.0, "device": "cpu", "mean": 0.5,
           "per_seed": [0.5], "seeds": 1, "episodes_per_seed": 2, "pooled_ci95": [0.1, 0.9], "seed_ci95": [0.5, 0.5]}
    (tmp_path / "tinytable.json").write_text(json.dumps({"seeds": [0], "episodes_per_seed": 2, "rows": [old]}))
    assert table.previous_rows(changed, [0], 2, redo=set())[0]["stale"].startswith("the row's config changed")
    assert table.previous_rows(TINY, [0], 2, redo=set())[0]["stale"] is None
    table.write_table(changed, {"title": "t", "seeds": [0], "episodes_per_seed": 2,
                                "rows": table.previous_rows(changed, [0], 2, redo=set())})
    md = (tmp_path / "tinytable.md").read_text()
    assert "(`leaf-l2`) [1] |" in md and "[1] the row's config changed after this was evaluated" in md


def test_eval_refuses_checkpoints_trained_under_another_definition(results_dir):
    """A cell trained, then redefined (another flaw here), must be trained again, not evaluated as the new row."""
    row = TINY.row("leaf-l2")
    cfg = table.cell_config(TINY, "point_nav", row, None)
    root = table.cell_root(TINY, "point_nav", row)
    table.write_train_record(root, {"seeds": [0], "devices": ["cpu"]})
    checkpoint.write_config(root / "seed0", dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, flaw="noisy")))
    with pytest.raises(SystemExit, match=r"seed0: trained with another config .*fields data\.flaw\)"):
        table.eval_cell(TINY, "point_nav", row, [0], episodes=2, iterations=None)
