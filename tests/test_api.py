"""The Python API (leafjax/api.py): docs/api.md's example run as it stands there, on the tiny preset."""

import json
import re

import jax
import numpy as np
import pytest
from clitools import ROOT, last_json, run_in_process

import eval as eval_cli
import leafjax

EPISODES = 6
# what the example says -> what the test runs instead (each must occur exactly once, so the doc cannot drift)
SUBSTITUTIONS = {'"point_nav-biased"': '"tiny"', "episodes=200": f"episodes={EPISODES}"}


def doc_example() -> str:
    """docs/api.md's first python code block, with :data:`SUBSTITUTIONS` made."""
    (code, *_) = re.findall(r"```python\n(.*?)```", (ROOT / "docs" / "api.md").read_text(), re.S)
    for said, run in SUBSTITUTIONS.items():
        assert code.count(said) == 1, f"docs/api.md's example no longer says {said} once"
        code = code.replace(said, run)
    return code


@pytest.fixture(scope="module")
def example(tmp_path_factory, tiny_data_dir):
    """The namespace the example leaves, run in a fresh folder whose data/ is the tiny preset's."""
    where = tmp_path_factory.mktemp("api")
    (where / "data").symlink_to(tiny_data_dir)
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(where)
        namespace = {}
        exec(compile(doc_example(), "docs/api.md", "exec"), namespace)
    return where, namespace


@pytest.mark.slow
def test_the_doc_example_trains_adapts_and_evaluates(example):
    where, ns = example
    assert "train_success" in ns["metrics"] and (where / "runs/pn/metrics.csv").exists()
    proc = ns["proc"]
    assert proc.config.iterations == proc.iteration == leafjax.preset("tiny").iterations
    assert jax.tree.structure(proc.alpha) == jax.tree.structure(proc.theta)
    assert ns["action"].shape == ns["demos"].task(0).actions.shape[-1:]
    assert ns["actions"].shape == ns["demos"].task(0).actions.shape[1:]
    for key in ("task", "method", "flaw", "fold", "episodes", "success_rate", "ci95"):
        assert key in ns["report"], key
    assert ns["report"]["episodes"] == EPISODES and ns["report"]["fold"] == 4


@pytest.mark.slow
def test_the_policy_is_jit_and_vmap_able(example):
    _, ns = example
    policy, obs = ns["policy"], ns["demos"].task(0).obs[0]  # [T, obs]
    one = np.stack([policy(o) for o in obs])
    np.testing.assert_allclose(jax.jit(policy)(obs[0]), one[0], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(jax.vmap(policy)(obs), one, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(jax.jit(lambda p, o: jax.vmap(p)(o))(policy, obs), one, rtol=1e-5, atol=1e-6)


@pytest.mark.slow
def test_demos_of_ones_own_adapt_as_a_loaded_folds_do(example):
    _, ns = example
    proc, task = ns["proc"], ns["demos"].task(0)
    own = leafjax.Demos(obs=np.asarray(task.obs), actions=np.asarray(task.actions), mask=np.asarray(task.mask))
    np.testing.assert_allclose(proc.adapt(own)(task.obs[0, 0]), ns["action"], rtol=1e-5, atol=1e-6)
    unadapted = proc.adapt(task, inner_steps=0)
    assert all(np.array_equal(a, b) for a, b in zip(jax.tree.leaves(unadapted.theta), jax.tree.leaves(proc.theta)))


@pytest.mark.slow
def test_evaluate_gives_what_eval_py_prints(example, capsys):
    where, ns = example
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(where)
        code, stdout, err = run_in_process(eval_cli.main, ["runs/pn", "--fold", "4", "--episodes", EPISODES], capsys)
    assert code == 0, err
    printed = last_json(stdout)
    assert json.loads(json.dumps(ns["report"])) == printed  # every key, the successes among them


def test_the_api_names_resolve_lazily_and_evaluate_is_callable():
    import leafjax.evaluate as module

    assert callable(leafjax.evaluate) and leafjax.evaluate is module  # the submodule, callable as the API's
    assert {"preset", "train", "load", "load_demos", "evaluate", "Demos", "Procedure", "Policy"} <= set(dir(leafjax))
    assert leafjax.preset("tiny", seed=7).seed == 7
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        leafjax.nope  # noqa: B018
