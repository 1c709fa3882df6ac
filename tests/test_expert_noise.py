"""experiments.expert_noise on the cheapest family: the expert alone succeeds, and the noise reaches the actions."""

from experiments.expert_noise import noisy_expert_episodes
from tasks.registry import make


def test_noise_reaches_the_actions():
    family = make("point_nav")
    clean = noisy_expert_episodes(family, 0.0, episodes=8, seed=0)
    assert clean["final_success"] == 1.0 and clean["ever_success"] == 1.0 and clean["episodes"] == 8
    # Unit-variance noise on actions clipped to [-1, 1] keeps the point mass from ending within 2 cm.
    loud = noisy_expert_episodes(family, 1.0, episodes=8, seed=0)
    assert loud["final_success"] < 0.5 and loud["mean_return"] < clean["mean_return"]
    # the clean expert is in success by the horizon; noise delays it (or never: horizon + 1)
    assert 1 <= clean["first_success_step"]["p90"] <= family.horizon
    assert loud["first_success_step"]["median"] > clean["first_success_step"]["median"]
