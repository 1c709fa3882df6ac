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
from leafjax.config import to_dict
from leafjax.evaluate import evaluate_runs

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

    # shipped copies (config, metrics, the one checkpoint eval uses) evaluate exactly like the runs
    assert ship.main([str(cell), str(results_dir / "shipped")]) == 0
    shipped = results_dir / "shipped" / "seed1"
    assert sorted(p.name for p in (shipped / "checkpoints").iterdir()) == ["3"]
    assert json.loads((results_dir / "shipped" / "train.json").read_text()) == record  # resumable in its seed groups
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
    """Pick's θ source trained 100 iterations (its LeaF rows started from those); door's the preset's 600."""
    from experiments.table2 import TABLE2

    row = TABLE2.row("meta-imitation")
    assert table.cell_config(TABLE2, "pick", row, None).iterations == 100
    assert table.cell_config(TABLE2, "door", row, None).iterations == 600
    assert table.cell_config(TABLE2, "pick", row, 3).iterations == 3  # --iterations (smoke tests) over the row's


def test_a_variant_row_has_its_own_key_run_dir_and_config():
    """Table 2's door leaf-metric with the KL early stop: a second leaf-metric row, apart from the first."""
    from experiments.table2 import DOOR_METRIC_TARGET_KL, TABLE2

    assert Row("m", "leaf-critic", {}, flaw="mixed", variant="kl").key == "leaf-critic+mixed+kl"
    kl_row, plain = TABLE2.row("leaf-metric+kl"), TABLE2.row("leaf-metric")
    cfg = table.cell_config(TABLE2, "door", kl_row, None)
    assert (cfg.method, cfg.data.flaw, cfg.target_kl) == ("leaf-metric", "gesture", DOOR_METRIC_TARGET_KL) and cfg.target_kl > 0
    assert table.cell_config(TABLE2, "door", plain, None).target_kl == 0
    assert table.cell_root(TABLE2, "door", kl_row) != table.cell_root(TABLE2, "door", plain)
    more = Row("m", "leaf-l2", {"point_nav": 1}, data={"point_nav": {"n_tasks": 70}}, variant="t70")
    more_cfg, base_cfg = (table.cell_config(TINY, "point_nav", r, None) for r in (more, TINY.row("leaf-l2")))
    assert table.config_changes(more_cfg, base_cfg) == ["data.n_tasks"] and more_cfg.data.n_tasks == 70
    step = table.cell_config(TABLE2, "door", TABLE2.row("leaf-metric+step200"), None)  # the third: only the step-down
    assert table.config_changes(step, table.cell_config(TABLE2, "door", plain, None)) == ["meta_lr_drop", "meta_lr_drop_at"]
    assert (step.meta_lr_drop_at, step.meta_lr_drop) == (200, 0.1)
    mixed, capped = (table.cell_config(TABLE2, "door", TABLE2.row(k), None)
                     for k in ("leaf-critic+mixed", "leaf-critic+mixed+cap125"))  # only the reward's cap differs
    assert table.config_changes(capped, mixed) == ["door_progress_cap"] and capped.door_progress_cap == 1.25
    assert capped.data == mixed.data and capped.data.flaw == "mixed"  # so both rows use one dataset
    linear, long = (table.cell_config(TABLE2, "pick", TABLE2.row(k), None)
                    for k in ("leaf-metric+linear", "leaf-metric+linear-long"))  # only the schedule's length differs
    assert table.config_changes(long, linear) == ["iterations", "meta_lr_drop_at"]
    assert (linear.iterations, linear.meta_lr_drop_at, long.iterations, long.meta_lr_drop_at) == (600, 430, 800, 600)
    assert long.data == linear.data and long.init_from == linear.init_from  # one dataset, one theta source
    critic, critic_long = (table.cell_config(TABLE2, "pick", TABLE2.row(k), None) for k in ("leaf-critic", "leaf-critic+long"))
    assert table.config_changes(critic_long, critic) == ["iterations", "meta_lr_drop_at"]
    assert (critic_long.iterations, critic_long.meta_lr_drop_at) == (long.iterations, long.meta_lr_drop_at)
    critic_envs = table.cell_config(TABLE2, "pick", TABLE2.row("leaf-critic+long-envs40"), None)
    assert table.config_changes(critic_envs, critic_long) == ["envs_per_task"] and critic_envs.envs_per_task == 40
    critic_470 = table.cell_config(TABLE2, "pick", TABLE2.row("leaf-critic+envs40-step470"), None)
    assert table.config_changes(critic_470, critic_envs) == ["iterations", "meta_lr_drop_at"]
    assert (critic_470.iterations, critic_470.meta_lr_drop_at, critic_470.meta_lr_drop) == (700, 470, 0.1)
    stepped = table.cell_config(TABLE2, "door", TABLE2.row("leaf-critic+mixed+cap125-step100"), None)
    assert table.config_changes(stepped, capped) == ["meta_lr_drop", "meta_lr_drop_at"] and stepped.data == mixed.data
    assert (stepped.meta_lr_drop_at, stepped.meta_lr_drop, stepped.door_progress_cap) == (100, 0.1, 1.25)
    envs = table.cell_config(TABLE2, "door", TABLE2.row("leaf-critic+mixed+cap125-step100-envs40"), None)
    assert table.config_changes(envs, stepped) == ["envs_per_task"] and envs.envs_per_task == 40 == 2 * stepped.envs_per_task
    linear_envs = table.cell_config(TABLE2, "pick", TABLE2.row("leaf-metric+linear-envs40"), None)
    assert table.config_changes(linear_envs, linear) == ["envs_per_task"] and linear_envs.data == linear.data
    envs_long = table.cell_config(TABLE2, "pick", TABLE2.row("leaf-metric+linear-envs40-long"), None)
    assert table.config_changes(envs_long, linear_envs) == ["iterations"] and envs_long.iterations == 800
    assert envs_long.meta_lr_drop_at == linear_envs.meta_lr_drop_at == 430  # so it resumes the fourth row at 600
    tasks = table.cell_config(TABLE2, "door", TABLE2.row("leaf-critic+mixed+cap125-step100-envs40-tasks2000"), None)
    assert table.config_changes(tasks, envs) == ["data.n_tasks"] and tasks.data.n_tasks == 2000


def test_a_kept_row_is_marked_once_its_definition_changes(tmp_path, monkeypatch):
    """An earlier run's cell stands for its row only under the config it was evaluated with."""
    cfg = table.cell_config(TINY, "point_nav", TINY.row("leaf-l2"), None)
    cell = {"family": "point_nav", "key": "leaf-l2", "method": "leaf-l2", "config": table.config_fingerprint(cfg)}
    assert table.staleness(TINY, cell) is None
    assert table.config_fingerprint(dataclasses.replace(cfg, seed=3)) == cell["config"]  # seeds share a definition
    # a field added later leaves the hash as it was at its neutral value, and changes it otherwise
    before = {k: v for k, v in to_dict(dataclasses.replace(cfg, seed=0)).items()
              if k not in ("validation_fold", "door_progress_cap")}
    before["data"] = {k: v for k, v in before["data"].items() if k not in ("expert_speed", "bias_seed", "expert_gain")}
    assert cell["config"] == hashlib.sha256(json.dumps(before, indent=2, sort_keys=True).encode()).hexdigest()[:12]
    assert table.config_fingerprint(dataclasses.replace(cfg, validation_fold=0)) != cell["config"]
    assert table.config_fingerprint(dataclasses.replace(cfg, door_progress_cap=1.25)) != cell["config"]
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


def shipped_row_config(tab, cell_dir: Path):
    """``cell_dir``'s (FAMILY/ROW) row config now, after checking every seed dir under it trained with it."""
    cfg = table.cell_config(tab, cell_dir.parent.name, tab.row(cell_dir.name), None)
    for seed_dir in sorted(cell_dir.glob("seed*")):
        assert table.config_changes(checkpoint.read_config(seed_dir), cfg) == [], seed_dir
    return cfg


def test_shipped_cells_are_their_rows_current_definition():
    """Each cell shipped under checkpoints/ trained under its table row's config now, and the table's
    cell carries that config's fingerprint: a row redefined without retraining fails here."""
    from experiments.tables import TABLES

    root = Path(__file__).resolve().parents[1]
    checked = 0
    for tab in TABLES:
        cells = {(r["family"], r.get("key", r["method"])): r for r in json.loads((root / f"results/{tab.name}.json").read_text())["rows"]}
        for cell_dir in sorted((root / "checkpoints" / tab.name).glob("*/*")):
            family, key = cell_dir.parent.name, cell_dir.name
            cfg = shipped_row_config(tab, cell_dir)
            assert cells[(family, key)]["config"] == table.config_fingerprint(cfg), cell_dir
            assert table.staleness(tab, cells[(family, key)]) is None
            checked += 1
        for cell_dir in sorted((root / "checkpoints" / "unfinished" / tab.name).glob("*/*")):  # kept to resume
            family, key = cell_dir.parent.name, cell_dir.name
            cfg = shipped_row_config(tab, cell_dir)
            for seed_dir in sorted(cell_dir.glob("seed*")):
                assert checkpoint.manager(seed_dir, cfg.keep_checkpoints).latest_step() < cfg.iterations, seed_dir
            assert (family, key) not in cells, f"{cell_dir} is unfinished but its table has the cell"
    assert checked >= 12  # 2 Table 1 cells, 10 Table 2 cells (2026-12-22)
