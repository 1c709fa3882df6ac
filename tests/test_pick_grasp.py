"""experiments.pick_grasp's readouts, by hand on a two-box, three-step stand-in for the family."""

from types import SimpleNamespace

import numpy as np

from experiments.pick_grasp import grasp_stages, summary
from tasks import gripper


def test_grasp_stages_by_hand():
    # episode 0: reaches box 1 (the goal) at t=1 with the fingers on it, lifts it 2 cm; box 0 stays.
    # episode 1: the same path, but the fingers are already shut at t=1, and nothing rises.
    hand = np.array([[0.0, 0.0, 0.1], [0.1, 0.0, 0.02], [0.1, 0.0, 0.05]])
    box0 = np.array([[-0.1, 0.0, 0.02]] * 3)
    box1 = np.array([[0.1, 0.0, 0.02], [0.1, 0.0, 0.02], [0.1, 0.0, 0.04]])
    still1 = np.array([[0.1, 0.0, 0.02]] * 3)
    objects = np.stack([np.stack([box0, box1], 1), np.stack([box0, still1], 1)])  # [E=2, T=3, 2, 3]
    closure = np.array([[0.0, 0.025, 0.025], [0.0, 0.040, 0.040]])
    family = SimpleNamespace(n_doors=0, effector=lambda obs: np.stack([hand, hand]),
                             obs_objects=lambda obs: objects, obs_closure=lambda obs: closure)
    stages = grasp_stages(family, np.zeros((2, 3, 1)), np.array([1, 1]))
    np.testing.assert_allclose(stages["min_reach"], [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(stages["closure_at_min_reach"], [0.025, 0.040])
    assert 0.025 < gripper.CLOSURE_ON_BOX + gripper.BOX_SQUEEZE[1] < 0.040  # so only episode 1 shut its fingers early
    assert stages["closed_early"].tolist() == [False, True]
    np.testing.assert_allclose(stages["goal_lift"], [0.02, 0.0], atol=1e-12)
    np.testing.assert_allclose(stages["any_lift"], [0.02, 0.0], atol=1e-12)
    assert gripper.LIFT == 0.10  # the goal location: 10 cm above the start, so 8 and 10 cm short
    np.testing.assert_allclose(stages["end_to_goal"], [0.08, 0.10], atol=1e-12)
    out = summary(stages, np.array([True, False]))
    assert out == {"episodes": 2, "success": 0.5, "median_min_reach_cm": 0.0, "within_1cm": 1.0,
                   "closed_early": 0.5, "goal_box_lifted": 0.5, "any_box_lifted": 0.5, "median_goal_lift_cm": 1.0,
                   "median_end_to_goal_cm": 9.0, "ends_within_2cm_of_goal": 0.0}
