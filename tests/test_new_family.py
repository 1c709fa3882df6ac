"""docs/new_family.md's worked example (examples/slider.py) plugs into the registry, the recorder,
the flaws and the learner like a family of the project."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from examples.slider import SUCCESS_RADIUS, Slider, register
from leafjax.config import DataConfig
from leafjax.demos import generate
from leafjax.meta import Learner
from leafjax.presets import get_preset
from tasks.registry import FAMILIES, make


@pytest.fixture(scope="module")
def slider():
    register()
    yield make("slider")
    FAMILIES.pop("slider")
    make.cache_clear()


def test_registered_and_sized(slider):
    assert isinstance(slider, Slider) and "slider" in FAMILIES
    assert (slider.observation_size, slider.action_size, slider.horizon) == (8, 1, 40)


def test_expert_succeeds_and_a_biased_one_misses(slider):
    def episode(task, key, offset):
        def body(state, _):
            return slider.step(state, slider.expert(state, task, offset)), None

        final, _ = jax.lax.scan(body, slider.reset_to_task(key, task), None, length=slider.horizon)
        return slider.success(final), final.obs

    keys = jax.random.split(jax.random.PRNGKey(0), 16)
    tasks = jax.vmap(slider.sample_task)(keys)
    run = jax.jit(jax.vmap(episode, (0, 0, None)))
    ok, obs = run(tasks, keys, jnp.zeros(1))
    assert ok.all()
    np.testing.assert_allclose(slider.effector(obs)[:, 0], jax.vmap(lambda t: t.goal[0])(tasks), atol=SUCCESS_RADIUS)
    missed, _ = run(tasks, keys, jnp.full(1, 0.05))
    assert not missed.any()


def test_records_flawed_demos_and_adapts(slider):
    data = DataConfig(family="slider", flaw="truncated", steps_left=12, n_tasks=6, n_demos=2)
    demo_set = generate(slider, data)
    assert demo_set.demos.obs.shape == (6, 2, 40, 8) and demo_set.demos.actions.shape == (6, 2, 40, 1)
    assert np.asarray(demo_set.demos.mask).sum(-1).tolist() == [[12, 12]] * 6
    cfg = dataclasses.replace(get_preset("tiny"), data=data)
    learner = Learner(cfg, slider)
    params = learner.init_state(0).params
    demos0 = jax.tree.map(lambda x: x[0], demo_set.demos)
    theta = learner.adapt(params, demos0, cfg.inner_steps)
    assert learner.policy_mean(theta, demos0.obs).shape == (2, 40, 1)
