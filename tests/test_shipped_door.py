"""A shipped door-gesture seed (leaf-critic, seed 100) on a CPU: it opens the door its gesture
demos point at after its 4 meta-learned steps, and none before (theta alone)."""

from pathlib import Path

import pytest

from leafjax.config import DataConfig
from leafjax.dataset import ensure_dataset
from leafjax.evaluate import evaluate_runs_at_steps
from tasks.registry import make

CHECKPOINT = Path(__file__).resolve().parents[1] / "checkpoints/door-gesture/seed100"


@pytest.fixture(scope="module")
def fresh_gesture_demos(tmp_path_factory):
    """50 new door tasks (dataset seed 1, not the checkpoint's 0): layouts and goals it never saw."""
    cfg = DataConfig(family="door", flaw="gesture", n_tasks=50, seed=1)
    return ensure_dataset(make("door"), cfg, tmp_path_factory.mktemp("door_gesture"))


@pytest.mark.slow
def test_shipped_door_checkpoint_needs_its_adaptation(fresh_gesture_demos):
    # 200 of 200 on its held-out fold; 2 of 200 with --inner-steps 0 (checkpoints/MANIFEST.json)
    (adapted,), (alone,) = evaluate_runs_at_steps([CHECKPOINT], (4, 0), fold=4, demos_path=fresh_gesture_demos,
                                                  episodes=40, log=lambda *_: None)
    for result, k in ((adapted, 4), (alone, 0)):
        assert result["checkpoint_iteration"] == 400 and result["episodes"] == 40 and result["inner_steps"] == k
    assert 0.8 <= adapted["success_rate"] <= 1.0, adapted
    assert alone["success_rate"] <= 0.1, alone
