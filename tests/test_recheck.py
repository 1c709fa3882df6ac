"""experiments.recheck: its pass rule on hand-computed counts, the rows it finds, and its resume."""

import json

import pytest

from experiments import recheck


def test_a_cell_passes_inside_the_interval_with_theta_alone_at_chance():
    # 196 + 182 + 193 = 571 of 600 = 0.95167, inside [0.9314, 0.9661]; 0 of 600 alone: Wilson [0, 0.0064]
    v = recheck.verdict((0.9314, 0.9661), [196, 182, 193], [0, 0, 0], 200, 1 / 3)
    assert v["rate"] == pytest.approx(571 / 600) and v["inside"] and v["at_chance"] and v["passed"]
    assert v["alone_ci95"][0] == 0.0 and v["alone_ci95"][1] == pytest.approx(0.00636, abs=1e-5)


def test_a_rate_outside_the_table_interval_fails():
    v = recheck.verdict((0.9314, 0.9661), [196, 182, 170], [0, 0, 0], 200, 1 / 3)  # 548 / 600 = 0.913
    assert not v["inside"] and v["at_chance"] and not v["passed"]
    assert not recheck.verdict((0.9314, 0.9661), [200, 200, 200], [0, 0, 0], 200, 1 / 3)["inside"]  # above too


def test_theta_alone_better_than_chance_fails():
    # Of 600, 222 alone has a Wilson interval from 0.3323 (reaches 1/3: chance), 223 from 0.3339 (above it)
    at = recheck.verdict((0.9, 1.0), [190, 190, 190], [74, 74, 74], 200, 1 / 3)
    above = recheck.verdict((0.9, 1.0), [190, 190, 190], [75, 74, 74], 200, 1 / 3)
    assert at["at_chance"] and at["passed"]
    assert not above["at_chance"] and not above["passed"] and above["inside"]


def test_chance_is_one_over_the_goals():
    assert recheck.chance("door") == pytest.approx(1 / 3)  # three doors
    assert recheck.chance("pick") == pytest.approx(1 / 3)  # three boxes
    assert recheck.chance("mixed") == pytest.approx(1 / 6)


def _table():
    row = lambda family, key: {"family": family, "key": key, "mean": 0.95, "pooled_ci95": [0.93, 0.97]}
    return {"rows": [row("door", "leaf-critic"), row("pick", "leaf-critic"), row("pick", "bc-few")]}


@pytest.fixture
def shipped(tmp_path, monkeypatch):
    for cell in ("door/leaf-critic", "pick/leaf-critic"):
        for s in range(3):
            (tmp_path / cell / f"seed{s}").mkdir(parents=True)
    monkeypatch.setattr(recheck, "SHIPPED", tmp_path)
    return tmp_path


def test_shipped_rows_are_those_with_checkpoints(shipped):
    assert [r["cell"] for r in recheck.shipped_rows(_table())] == ["door/leaf-critic", "pick/leaf-critic"]
    assert [r["cell"] for r in recheck.shipped_rows(_table(), ["pick/leaf-critic"])] == ["pick/leaf-critic"]
    with pytest.raises(SystemExit, match="pick/bc-few"):
        recheck.shipped_rows(_table(), ["pick/bc-few"])  # a row of the table, but nothing ships for it


def test_a_rerun_skips_the_seeds_already_rechecked(shipped, tmp_path, monkeypatch):
    calls = []

    def fake_eval_py(run_dir, episodes):
        calls.append(run_dir.name)
        return [{"run_dir": str(run_dir), "episodes": episodes, "inner_steps": k, "successes": n}
                for k, n in ((4, 190), (0, 1))]

    monkeypatch.setattr(recheck, "eval_py", fake_eval_py)
    out = tmp_path / "recheck.jsonl"
    seed0 = str(shipped / "pick/leaf-critic/seed0")
    out.write_text("".join(json.dumps({"run_dir": seed0, "episodes": 200, "inner_steps": k, "successes": n}) + "\n"
                           for k, n in ((4, 196), (0, 0))))
    row = recheck.shipped_rows(_table(), ["pick/leaf-critic"])[0]
    c = recheck.recheck_cell(row, 200, out)
    assert calls == ["seed1", "seed2"]  # seed 0 was in the file
    assert c["adapted"] == [196, 190, 190] and c["alone"] == [0, 1, 1] and c["passed"]
    assert len(out.read_text().splitlines()) == 6
    calls.clear()
    recheck.recheck_cell(row, 200, out)
    assert calls == []
    recheck.recheck_cell(row, 100, out)  # another episode count is another check
    assert calls == ["seed0", "seed1", "seed2"]
