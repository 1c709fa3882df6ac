"""A task family from a module outside leafjax/ and tasks/, as a user writes one: point_nav's scene and
expert through its public API, with a looser success test of its own (3 cm). ``train.py --data.family
tests.byo_family:Family`` imports it; tests/test_byo_family.py trains and evaluates on it."""

from __future__ import annotations

import jax
from mujoco import mjx

from tasks.base import TargetsTask
from tasks.point_nav import PointNav

SUCCESS_RADIUS = 0.03  # m


class Family(PointNav):
    """point_nav, a hit within 3 cm of the goal (a user's own family, for the tests)."""

    name = "byo_point_nav"

    def is_success(self, data: mjx.Data, task: TargetsTask) -> jax.Array:
        return self.goal_distance(data, task) < SUCCESS_RADIUS
