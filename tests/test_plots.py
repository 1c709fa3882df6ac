"""The pictures: a learning curve from a metrics.csv, a paper table's chart from results/table1.json."""

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from leafjax.logs import tag
from leafjax.plots import learning_curve, read_metrics, smooth, table_bars

ROOT = Path(__file__).resolve().parents[1]


def test_smooth_is_a_trailing_mean():
    assert smooth([1.0, 3.0, 5.0, 7.0], 2) == [1.0, 2.0, 4.0, 6.0]
    assert smooth([2.0, 4.0], 5) == [2.0, 3.0]


def test_tags_group_the_metrics():
    assert tag("train_success") == "success/post_adaptation" and tag("pre_success") == "success/pre_adaptation"
    assert tag("something_new") == "train/something_new"


def not_blank(path: Path) -> bool:
    with Image.open(path) as image:
        return np.asarray(image.convert("L")).std() > 10


def test_learning_curve_from_a_resumed_older_csv(tmp_path):
    # rows 1-2 from a version without pre_success, rows 3-4 after resuming with it
    (tmp_path / "metrics.csv").write_text(
        "iteration,wall_time,train_success,pre_success\n1,20,0.0,\n2,21,0.2,\n3,22,0.5,0.1\n4,23,0.9,0.1\n")
    m = read_metrics(tmp_path / "metrics.csv")
    assert m["train_success"] == [0.0, 0.2, 0.5, 0.9] and np.isnan(m["pre_success"][:2]).all()
    assert learning_curve(tmp_path) == tmp_path / "learning_curve.png" and not_blank(tmp_path / "learning_curve.png")


@pytest.mark.skipif(not (ROOT / "results/table1.json").exists(), reason="no measured Table 1")
def test_table1_chart(tmp_path):
    out = table_bars(json.loads((ROOT / "results/table1.json").read_text()), tmp_path / "t1.png")
    assert not_blank(out)


def test_window_means_by_hand():
    from leafjax.plots import window_means

    assert window_means([1.0, 3.0, 2.0, 4.0, 9.0], 2) == [2.0, 3.0, 9.0]


def test_column_summary_by_hand():
    """A column over iterations 2..4 of five: total, median, first, least and largest of 5, 1, 3."""
    from leafjax.plots import column_summary

    metrics = {"iteration": [1.0, 2.0, 3.0, 4.0, 5.0], "iteration_s": [60.0, 5.0, 1.0, 3.0, 2.0]}
    assert column_summary(metrics, "iteration_s", 2, 4) == {"total": 9.0, "median": 3.0, "first": 5.0, "min": 1.0,
                                                            "max": 5.0}
    with pytest.raises(SystemExit, match="no column 'kl'"):
        column_summary(metrics, "kl", 1, 5)
    with pytest.raises(SystemExit, match="no iteration in 7..9"):
        column_summary(metrics, "iteration_s", 7, 9)
