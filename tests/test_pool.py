"""Pooling an experiment's replicates (experiments/pool.py), against hand-computed figures."""

import json

import numpy as np
import pytest

from experiments import pool
from experiments.common import t_interval
from leafjax.cli import BadInput
from leafjax.evaluate import wilson_interval


def cell(per_seed, family="reacher", key="leaf-metric", config="abc", episodes=200, device="cpu:cpu"):
    return {"family": family, "key": key, "method": key, "row": "LeaF", "paper": 90, "config": config,
            "device": device, "train_wall_s": 1.0, "per_seed": per_seed, "episodes_per_seed": episodes,
            "mean": float(np.mean(per_seed)),
            "seed_ci95": [0.0, 1.0], "pooled_ci95": [0.0, 1.0]}


def test_pooled_cell_hand_values():
    # 182 + 175 + 179 and 178 + 162 + 177 of 200 each: 1053 of 1200
    out = pool.pool_cells([cell([0.91, 0.875, 0.895]), cell([0.89, 0.81, 0.885])])
    assert out["seeds"] == 6 and out["mean"] == pytest.approx(1053 / 1200)
    np.testing.assert_allclose(out["pooled_ci95"], np.round(wilson_interval(1053, 1200), 4))
    np.testing.assert_allclose(out["seed_ci95"], np.round(t_interval([0.91, 0.875, 0.895, 0.89, 0.81, 0.885]), 4))


def test_pool_refuses_other_configs_and_shared_seeds():
    with pytest.raises(BadInput, match="different configs"):
        pool.pool_cells([cell([0.5]), cell([0.5], config="other")])
    with pytest.raises(BadInput, match="share seeds"):
        pool.pool([{"seeds": [0, 1], "rows": []}, {"seeds": [1, 2], "rows": []}])


def test_pool_leaves_cells_one_replicate_lacks_unpooled():
    a = {"seeds": [0], "rows": [cell([1.0]), cell([0.25], key="bc-few")]}
    b = {"seeds": [1], "rows": [cell([0.5])]}
    rows = {tuple(r["cell"]): r for r in pool.pool([a, b])["rows"]}
    assert rows[("reacher", "leaf-metric")]["pooled"]["mean"] == 0.75
    assert rows[("reacher", "bc-few")]["pooled"] is None and rows[("reacher", "bc-few")]["replicates"][1] is None
    text = pool.markdown("t", pool.pool([a, b]), [a, b])
    assert "| reacher bc-few | 90 | 25.0" in text and text.rstrip().endswith("| - | - |")


def test_merge_refuses_a_table(tmp_path):
    """A table is rebuilt from results/seeds (experiments.table.render): there are no pieces to merge."""
    path = tmp_path / "piece.json"
    path.write_text(json.dumps({"title": "t", "seeds": [3], "episodes_per_seed": 200, "rows": [cell([0.1])]}))
    with pytest.raises(BadInput, match="--stage render"):
        pool.merge("table1", tmp_path / "gpu", [path])
    assert not (tmp_path / "gpu").exists()


def test_the_command_says_what_is_wrong_in_one_line(tmp_path, capsys):
    for d, seeds in (("a", [0]), ("b", [0])):
        (tmp_path / d).mkdir()
        (tmp_path / d / "t1.json").write_text(json.dumps({"seeds": seeds, "rows": [cell([0.5])]}))
    with pytest.raises(SystemExit) as stop:
        pool.run_main(pool.main, ["t1", str(tmp_path / "a"), str(tmp_path / "b")])
    assert stop.value.code == 2 and capsys.readouterr().err.strip().startswith("error: replicates share seeds")


def test_merge_adds_a_sweeps_later_points(tmp_path):
    def point(x, method, rate):
        return {"x": x, "method": method, "per_seed": [rate], "episodes_per_seed": 200, "mean": rate,
                "seed_ci95": [rate, rate], "pooled_ci95": [0.0, 1.0]}
    base = {"preset": "p", "seeds": [3], "episodes_per_seed": 200, "xlabel": "steps left", "leaf_train_wall_s": 1.0}
    paths = [tmp_path / "a.json", tmp_path / "b.json"]
    paths[0].write_text(json.dumps({**base, "device": "gpu", "rows": [point(50, "bc-few", 1.0), point(10, "bc-few", 0.9)]}))
    paths[1].write_text(json.dumps({**base, "device": "cpu", "rows": [point(2, "bc-few", 0.1)]}))
    out = pool.merge("fig5", tmp_path / "gpu", paths)
    assert [r["x"] for r in out["rows"]] == [50, 10, 2] and out["device"] == "gpu + cpu"
    csv_rows = (tmp_path / "gpu" / "fig5.csv").read_text().splitlines()
    assert len(csv_rows) == 4 and csv_rows[-1].startswith("2,bc-few,0.1000")
    (tmp_path / "plain.json").write_text(json.dumps({"seeds": [3], "episodes_per_seed": 200, "rows": []}))
    with pytest.raises(BadInput, match="not a sweep"):
        pool.merge("fig9", tmp_path / "gpu", [tmp_path / "plain.json"])
