"""experiments.policy_noise on the shipped point_nav run: the std replaces the policy's own and reaches the actions."""

from experiments.policy_noise import noise_rows

RUN = "checkpoints/point_nav-biased/seed100"


def test_sampled_std_reaches_the_actions():
    rows = noise_rows(RUN, [1e-3, 1.0], inner_steps=[4], episodes=16, fold=0)
    by_std = {r["std"]: r for r in rows}
    assert sorted(by_std) == [0.0, 1e-3, 1.0] and all(r["episodes"] == 16 and r["inner_steps"] == 4 for r in rows)
    mean, tiny, loud = by_std[0.0], by_std[1e-3], by_std[1.0]
    assert mean["success_rate"] >= 0.9  # the adapted mean action, as eval.py scores it (0.99 held out)
    # A 1 mm std changes next to nothing; unit-std actions (clipped to [-1, 1]) often miss the 2 cm target.
    assert abs(tiny["success_rate"] - mean["success_rate"]) <= 1 / 16
    assert loud["success_rate"] < mean["success_rate"] - 0.25 and loud["mean_return"] < mean["mean_return"]
