"""Where a run starts: ``--warm-start N`` (a meta-imitation stage in the run's own dir whose whole procedure
starts LeaF, so that its first adaptation is the stage's)."""

import dataclasses
import shutil

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from bench.common import start_state
from leafjax import sharding
from leafjax.errors import ConfigError
from leafjax.meta import Learner, loss_name
from leafjax.methods import get_method
from leafjax.presets import get_preset, with_method
from leafjax.runs import run_params
from leafjax.start import initial_state, warm_start_config, warm_start_dir
from leafjax.trainer import train_checked
from leafjax.types import Demos
from tasks import make


@pytest.mark.slow
def test_warm_start_trains_both_stages_in_one_run_dir_and_starts_as_the_stage(tiny_cfg, tmp_path):
    """One call trains meta-imitation into RUN/warm_start, then leaf-critic from its theta (at the run's
    own log-std), alpha and linear loss: the same adaptation as the stage's; a second call resumes both
    and trains nothing.  leaf-metric's first stage is the same run (its stage config is the same), so it
    is checked starting from a copy of it."""
    family = make(tiny_cfg.data.family)
    keys = jax.random.split(jax.random.PRNGKey(7), 3)
    demos = Demos(obs=jax.random.normal(keys[0], (2, 6, family.observation_size)),
                  actions=jax.random.normal(keys[1], (2, 6, family.action_size)), mask=jnp.ones((2, 6), bool))
    for method in ("leaf-critic", "leaf-metric"):
        cfg = dataclasses.replace(tiny_cfg, method=method, warm_start=2, init_log_std=-2.0, iterations=1)
        run = tmp_path / method
        if method == "leaf-critic":
            train_checked(cfg, run, quiet=True)
        else:
            shutil.copytree(warm_start_dir(tmp_path / "leaf-critic"), warm_start_dir(run))
        stage_cfg, src = run_params(warm_start_dir(run))
        assert stage_cfg == warm_start_config(cfg) and stage_cfg.iterations == 2
        assert stage_cfg.init_log_std == -1.0 and stage_cfg.meta_lr == 0.01  # the defaults, not the fine-tuning's
        assert len((warm_start_dir(run) / "metrics.csv").read_text().splitlines()) == 3
        learner = Learner(cfg, family)
        params = initial_state(learner, cfg, run).params
        np.testing.assert_array_equal(params.theta["log_std"], np.full_like(src.theta["log_std"], -2.0))
        for a, b in zip(jax.tree.leaves(({**params.theta, "log_std": src.theta["log_std"]}, params.alpha,
                                         params.phi["linear"])), jax.tree.leaves((src.theta, src.alpha, src.phi))):
            np.testing.assert_array_equal(a, b)
        source_learner = Learner(stage_cfg, family)
        mu = jax.random.normal(keys[2], (6, family.action_size))
        demo = jax.tree.map(lambda x: x[0], demos)
        np.testing.assert_allclose(learner.loss.value(params.phi, demo, mu),
                                   source_learner.loss.value(src.phi, demo, mu), rtol=1e-6)
        same_std = dataclasses.replace(params, theta={**params.theta, "log_std": src.theta["log_std"]})
        for a, b in zip(jax.tree.leaves(learner.adapt(same_std, demos, cfg.inner_steps)),
                        jax.tree.leaves(source_learner.adapt(src, demos, cfg.inner_steps))):
            np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
        if method == "leaf-critic":
            before = (run / "metrics.csv").read_text(), (warm_start_dir(run) / "metrics.csv").read_text()
            train_checked(cfg, run, quiet=True)  # both stages complete: resumed, nothing trained
            assert ((run / "metrics.csv").read_text(), (warm_start_dir(run) / "metrics.csv").read_text()) == before
    # bench.time_to_success starts from train.py's state
    tts = start_state(learner, sharding.mesh_for(cfg), run)
    for a, b in zip(jax.tree.leaves(tts.params), jax.tree.leaves(params)):
        np.testing.assert_array_equal(a[0], b)
    # a stage whose policy has other shapes than the run's is refused, not half loaded
    wider = dataclasses.replace(cfg, hidden=(8,))
    with pytest.raises(ConfigError, match="does not match"):
        initial_state(Learner(wider, family), wider, run)
    # a run stopped in its first stage resumes it only under the same config
    shutil.copytree(warm_start_dir(run), warm_start_dir(tmp_path / "stopped"))
    with pytest.raises(ConfigError, match="warm-start stage of another config .*n_meta"):
        train_checked(dataclasses.replace(cfg, n_meta=cfg.n_meta + 1), tmp_path / "stopped", quiet=True)


@pytest.mark.parametrize(("change", "match"), [
    ({"method": "leaf-l2"}, "only leaf-critic and leaf-metric"),
    ({"method": "meta-imitation"}, "only leaf-critic and leaf-metric"),
    ({"warm_start": -1}, "must be 0"),
])
def test_warm_start_refuses_what_it_cannot_start(tiny_cfg, tmp_path, change, match):
    cfg = dataclasses.replace(tiny_cfg, **{"method": "leaf-critic", "warm_start": 2, **change})
    with pytest.raises(ConfigError, match=match):
        train_checked(cfg, tmp_path / "run", quiet=True)
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(("method", "warm_start", "loss"), [
    ("leaf-critic", 0, "critic"), ("leaf-critic", 5, "critic-linear"),
    ("leaf-metric", 0, "metric"), ("leaf-metric", 5, "metric-linear"),
    ("leaf-l2", 0, "l2"), ("bc-few", 0, "l2"), ("meta-imitation", 0, "linear"),
])
def test_loss_name_by_method_and_warm_start(tiny_cfg, method, warm_start, loss):
    assert loss_name(get_method(method), dataclasses.replace(tiny_cfg, method=method, warm_start=warm_start)) == loss


def test_a_warm_started_presets_other_rows_train_from_scratch_at_its_first_stages_settings():
    pick = get_preset("pick-gesture")
    assert pick.warm_start > 0
    for method in ("meta-imitation", "leaf-l2", "bc-few", "bc-many"):
        row = with_method(pick, method)
        assert row == dataclasses.replace(warm_start_config(pick), method=method, iterations=pick.iterations)
    assert with_method(pick, "leaf-critic") == dataclasses.replace(pick, method="leaf-critic")
    door = get_preset("door-gesture")
    assert with_method(door, "leaf-l2") == dataclasses.replace(door, method="leaf-l2")
