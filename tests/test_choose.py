"""experiments.choose: a candidate trains with its validation fold kept out, and is scored on that fold."""

import json

import pytest

from experiments import choose
from leafjax.cli import BadInput
from leafjax.config import from_dict
from leafjax.errors import ConfigError
from leafjax.trainer import train_folds


@pytest.fixture
def results(tmp_path, monkeypatch):
    monkeypatch.setattr(choose, "ROOT", tmp_path / "choose")
    monkeypatch.setattr(choose, "RUNS", tmp_path / "runs")
    return tmp_path


def test_a_candidate_is_scored_on_its_validation_fold_and_listed(results, tiny_data_dir):
    flags = ["--preset", "tiny", "--data-dir", str(tiny_data_dir)]
    assert choose.main(["cand", "--fold", "1", "--seeds", "0", "--episodes", "3", "--quiet", "--", *flags]) == 0
    result = json.loads((results / "choose" / "cand.json").read_text())
    assert (result["fold"], result["seed_list"], result["train_flags"]) == (1, [0], flags)
    assert result["config"]["validation_fold"] == 1 and result["episodes_per_seed"] == 3
    saved = json.loads((results / "runs" / "cand" / "seed0" / "config.json").read_text())
    assert saved["validation_fold"] == 1 and train_folds(from_dict(saved)) == [0, 2, 3]
    summary = (results / "choose" / "README.md").read_text()
    assert "| cand | `--preset tiny --data-dir" in summary and "| 1 | [0] |" in summary
    with pytest.raises(BadInput, match="another setting"):  # a name stands for one setting
        choose.main(["cand", "--fold", "1", "--seeds", "0", "--stage", "eval", "--", *flags, "--hidden", "8"])


def test_the_held_out_fold_and_a_missing_setting_are_refused(results):
    with pytest.raises(ConfigError, match="held-out"):
        choose.main(["c", "--fold", "4", "--", "--preset", "tiny"])
    with pytest.raises(BadInput, match="after --"):
        choose.main(["c", "--fold", "0"])
    with pytest.raises(BadInput, match="not trained"):
        choose.main(["c", "--fold", "0", "--stage", "eval", "--", "--preset", "tiny"])
