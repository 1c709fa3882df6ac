"""The paper tables: each cell a preset's row under the protocol (experiments.seeds), the table rebuilt
from the cells' results/seeds files."""

import dataclasses
import json
import sys
from pathlib import Path

import pytest

from experiments import cells, common, seeds, ship, table
from experiments.table import Row, Table
from leafjax import checkpoint
from leafjax.config import Config
from leafjax.evaluate import evaluate_runs
from leafjax.presets import get_preset

TINY = Table(
    name="tinytable",
    title="tiny table",
    presets={"point_nav": "tiny"},
    rows=[Row("LeaF, L2 loss", "leaf-l2", {"point_nav": 100}), Row("scratch (few-shot)", "bc-few", {"point_nav": 0})],
)


def run_table(monkeypatch, *args: str) -> None:
    monkeypatch.setattr(sys, "argv", ["table"])
    table.main(TINY, "tiny table", ["--seeds", "0", "1", "--episodes", "8", "--quiet", *args])


@pytest.fixture
def results_dir(tmp_path, monkeypatch, tiny_data_dir):
    monkeypatch.chdir(tmp_path)  # the preset's data/ and results/ are relative
    (tmp_path / "data").symlink_to(tiny_data_dir)  # the tiny preset's dataset, already recorded
    results = tmp_path / "results"
    for module in (table, common):
        monkeypatch.setattr(module, "RESULTS", results)
    monkeypatch.setattr(seeds, "RUNS", results / "runs" / "recipes")
    return results


@pytest.mark.slow
def test_train_then_eval_stages_write_the_cells_and_the_table(results_dir, monkeypatch):
    run_table(monkeypatch, "--stage", "train")
    cell = results_dir / "runs" / "recipes" / "tiny"
    record = json.loads((cell / "train.json").read_text())
    assert record["seeds"] == [0, 1] and record["devices"] == [common.device()]
    assert not (results_dir / "tinytable.md").exists()  # training alone writes no table
    for seed in (0, 1):
        assert (cell / f"seed{seed}" / "checkpoints" / "3").is_dir()

    run_table(monkeypatch, "--stage", "eval")
    leaf = json.loads((results_dir / "seeds" / "tiny.json").read_text())
    assert [s["seed"] for s in leaf["seeds"]] == [0, 1] and leaf["fold"] == 4 and leaf["iterations"] == 3
    assert (results_dir / "seeds" / "tiny+bc-few.json").exists()
    rows = {r["key"]: r for r in json.loads((results_dir / "tinytable.json").read_text())["rows"]}
    assert rows["leaf-l2"]["measured"] and rows["leaf-l2"]["stale"] is None and rows["leaf-l2"]["train_wall_s"] > 0
    assert rows["leaf-l2"]["mean"] == leaf["summary"]["mean"]
    md = (results_dir / "tinytable.md").read_text()
    assert "(`tiny`)" in md and "(`tiny+bc-few`)" in md and (results_dir / "tinytable.png").exists()

    # shipped copies (config, metrics, the parameters eval uses, no optimiser state) evaluate exactly like the runs
    assert ship.main([str(cell), str(results_dir / "shipped")]) == 0
    shipped = results_dir / "shipped" / "seed1"
    assert (shipped / "params").is_dir() and not (shipped / "checkpoints").exists()
    again = evaluate_runs([shipped], episodes=8, log=lambda *_: None)[0]
    assert again["success_rate"] == leaf["seeds"][1]["success_rate"] and again["checkpoint_iteration"] == 3


def test_eval_of_an_untrained_cell_says_so(results_dir, monkeypatch):
    with pytest.raises(SystemExit, match="run --stage train first"):
        run_table(monkeypatch, "--stage", "eval", "--rows", "leaf-l2")


def test_seeds_trained_in_separate_calls_add_up(results_dir, monkeypatch):
    for seed in ("1", "0"):
        table.main(TINY, "tiny", ["--seeds", seed, "--quiet", "--stage", "train", "--rows", "bc-few"])
    record = json.loads((results_dir / "runs" / "recipes" / "tiny+bc-few" / "train.json").read_text())
    assert record["seeds"] == [0, 1] and record["runs"] == [[1], [0]] and record["devices"] == [common.device()]
    with pytest.raises(SystemExit, match=r"seeds \[2\] not trained"):
        table.main(TINY, "tiny", ["--seeds", "0", "1", "2", "--quiet", "--stage", "eval", "--rows", "bc-few"])
    with pytest.raises(SystemExit, match=r"overlap the runs \[\[1\], \[0\]\]"):
        table.main(TINY, "tiny", ["--seeds", "0", "1", "--quiet", "--stage", "train", "--rows", "bc-few"])


def test_train_wall_sums_the_runs_that_trained_the_seeds(tmp_path):
    for seed, walls in ((0, [4.0, 9.5]), (1, [4.0, 9.5]), (2, [2.5])):  # seeds 0 and 1 trained together
        (tmp_path / f"seed{seed}").mkdir()
        rows = "".join(f"{i + 1},{w}\n" for i, w in enumerate(walls))
        (tmp_path / f"seed{seed}" / "metrics.csv").write_text("iteration,wall_time\n" + rows)
    assert cells.train_wall(tmp_path, {"seeds": [0, 1, 2], "runs": [[0, 1], [2]]}) == 12.0
    assert cells.train_wall(tmp_path, {"seeds": [0, 1, 2]}) == 9.5  # an older record: one vmapped run
    assert cells.train_wall(tmp_path / "none", {"seeds": [0], "last_call_wall_s": 3.0}) == 3.0


def fake_result(cfg, rate: float, fingerprint=None) -> dict:
    seed_rows = [{"seed": s, "success_rate": rate, "successes": int(200 * rate), "episodes": 200,
                  "control": {"success_rate": 0.1, "successes": 20}} for s in (100, 101)]
    summary = {"mean": rate, "per_seed": [rate, rate], "seeds": 2, "episodes_per_seed": 200,
               "seed_ci95": [rate, rate], "pooled_ci95": [rate - 0.05, rate]}
    return {"config_fingerprint": fingerprint or cells.config_fingerprint(cfg), "seeds": seed_rows, "summary": summary,
            "control_summary": {**summary, "mean": 0.1}, "bar": 0.95, "passes": rate >= 0.95, "iterations": 3,
            "train_wall_s": 1.0, "train_devices": ["cpu:cpu"]}


def test_the_table_is_rebuilt_from_the_cells_files_in_its_order_and_marks_a_stale_one(tmp_path):
    """Rows in the table's order; a cell without a file is 'not run yet'; one scored under another
    definition than its row's now is marked."""
    results = tmp_path / "seeds"
    results.mkdir()
    few = table.cell_config(TINY, "point_nav", TINY.row("bc-few"))
    (results / "tiny+bc-few.json").write_text(json.dumps(fake_result(few, 0.0, fingerprint="0ld0ld0ld0ld")))
    payload = table.render(TINY, results, tmp_path)
    assert [r["key"] for r in payload["rows"]] == ["leaf-l2", "bc-few"]
    assert not payload["rows"][0]["measured"] and payload["rows"][1]["stale"]
    md = (tmp_path / "tinytable.md").read_text()
    assert "| not run yet |" in md and "(`tiny+bc-few`) [stale]" in md
    leaf = table.cell_config(TINY, "point_nav", TINY.row("leaf-l2"))
    (results / "tiny.json").write_text(json.dumps(fake_result(leaf, 0.97)))
    (results / "tiny+bc-few.json").write_text(json.dumps(fake_result(few, 0.0)))
    payload = table.render(TINY, results, tmp_path)
    assert all(r["measured"] and r["stale"] is None for r in payload["rows"])
    md = (tmp_path / "tinytable.md").read_text()
    assert md.index("`tiny`") < md.index("`tiny+bc-few`") and "0.970, 0.970" in md and "yes (0.95)" in md
    assert "[stale]" not in md


def test_a_fingerprint_names_a_definition_not_a_seed():
    cfg = table.cell_config(TINY, "point_nav", TINY.row("leaf-l2"))
    fp = cells.config_fingerprint(cfg)
    assert cells.config_fingerprint(dataclasses.replace(cfg, seed=3)) == fp  # seeds share a definition
    assert cells.config_fingerprint(dataclasses.replace(cfg, validation_fold=0)) != fp
    assert cells.config_fingerprint(dataclasses.replace(cfg, n_meta=cfg.n_meta + 1)) != fp
    assert cells.config_fingerprint(dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, bias_seed=5))) != fp


def test_data_stage_records_the_cells_datasets_and_trains_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # no data/ yet: the stage must record it
    run_table(monkeypatch, "--stage", "data", "--rows", "leaf-l2")
    folder = Path(capsys.readouterr().out.strip().splitlines()[-1])
    assert folder.parent == Path("data") and (folder / "metadata.json").is_file()
    assert not (tmp_path / "results").exists()  # nothing trained, no table


def test_pick_rows_are_the_preset_and_its_baselines_train_from_scratch():
    """Pick's LeaF rows are the warm-started preset; its other rows train from scratch at the first
    stage's settings (presets.with_method); --iterations (smoke tests) over every row's."""
    from experiments.table2 import TABLE2

    pick = get_preset("pick-gesture")
    assert table.cell_config(TABLE2, "pick", TABLE2.row("leaf-metric")) == pick
    mi = table.cell_config(TABLE2, "pick", TABLE2.row("meta-imitation"))
    assert (mi.warm_start, mi.iterations, mi.meta_lr) == (0, pick.iterations, Config().meta_lr)
    assert table.cell_config(TABLE2, "pick", TABLE2.row("leaf-critic"), 3).iterations == 3


def test_the_tables_have_the_papers_rows_and_their_cells_are_presets():
    """One row per row of the paper's tables; Table 2's mixed-demos cell is the door-mixed preset itself."""
    from experiments.table1 import TABLE1
    from experiments.table2 import TABLE2

    assert [r.key for r in TABLE1.rows] == ["bc-few", "bc-many", "meta-imitation", "meta-imitation-masked",
                                             "leaf-metric"]
    assert [r.key for r in TABLE2.rows] == ["bc-few", "bc-many", "meta-imitation", "leaf-l2", "leaf-metric",
                                             "leaf-critic", "leaf-critic+door-mixed"]
    mixed = TABLE2.row("leaf-critic+door-mixed")
    assert table.cell_config(TABLE2, "door", mixed) == get_preset("door-mixed")
    assert table.cell_name(TABLE2, "door", mixed) == "door-mixed"
    assert table.cell_config(TABLE2, "door", TABLE2.row("leaf-critic")) == get_preset("door-gesture")
    assert table.cell_name(TABLE1, "reacher", TABLE1.row("bc-few")) == "reacher-biased+bc-few"


def test_eval_refuses_checkpoints_trained_under_another_definition(results_dir, monkeypatch):
    """A cell trained, then redefined (another flaw here), must be trained again, not evaluated as the new row."""
    cfg = table.cell_config(TINY, "point_nav", TINY.row("leaf-l2"))
    root = results_dir / "runs" / "recipes" / "tiny"
    cells.write_train_record(root, {"seeds": [0], "devices": ["cpu"]})
    other = dataclasses.replace(cfg, seed=0, data=dataclasses.replace(cfg.data, flaw="noisy"))
    checkpoint.write_config(root / "seed0", other)
    with pytest.raises(SystemExit, match=r"seed0 holds a run with another config \(data\.flaw\)"):
        run_table(monkeypatch, "--stage", "eval", "--rows", "leaf-l2", "--seeds", "0")
