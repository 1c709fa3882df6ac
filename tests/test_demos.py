"""Flaw functions, the recorder, the fold split and the loader's validation."""

import dataclasses
import hashlib
import json
import shutil

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from leafjax import dataset as disk
from leafjax import demos
from leafjax.config import DataConfig
from leafjax.types import moving_frames
from tasks import make
from tasks.point_nav import HALF_WIDTH


@pytest.fixture(scope="module")
def family():
    return make("point_nav")


def small(flaw="perfect", **kw):
    return DataConfig(family="point_nav", flaw=flaw, n_tasks=20, n_demos=2, **kw)


@pytest.fixture(scope="module")
def dataset(family, tmp_path_factory):
    path = tmp_path_factory.mktemp("ds") / "biased"
    cfg = small("biased")
    disk.save(path, family, cfg, demos.generate(family, cfg))
    return path


def test_bias_vector_has_the_given_length():
    v = demos.bias_vector(jax.random.PRNGKey(3), 0.1, 2)
    np.testing.assert_allclose(jnp.linalg.norm(v), 0.1, rtol=1e-6)
    assert not jnp.allclose(v, demos.bias_vector(jax.random.PRNGKey(4), 0.1, 2))


def test_noisy_action_is_clipped_and_zero_noise_is_identity():
    a = jnp.array([0.5, -0.95])
    np.testing.assert_array_equal(demos.noisy_action(a, jax.random.PRNGKey(0), 0.0), a)
    noisy = demos.noisy_action(jnp.full((1000,), 0.9), jax.random.PRNGKey(0), 1.0)
    assert noisy.max() <= 1.0 and noisy.min() >= -1.0
    assert 0.3 < float(noisy.std()) < 1.0


def test_moving_frames_masks_the_still_frames_and_zero_keeps_all():
    # action norms 0.5, 0.1 (at the threshold: masked), 0.05, and 1.0 on a frame already masked
    d = demos.Demos(obs=jnp.zeros((4, 1)), actions=jnp.array([[0.3, 0.4], [0.06, 0.08], [0.0, 0.05], [1.0, 0.0]]),
                    mask=jnp.array([True, True, True, False]))
    np.testing.assert_array_equal(moving_frames(d, 0.1).mask, [True, False, False, False])
    assert moving_frames(d, 0.0) is d


def test_truncate_zeroes_and_masks_the_tail():
    d = demos.Demos(obs=jnp.arange(5.0)[:, None] + 1, actions=jnp.arange(5.0)[:, None] + 10,
                    mask=jnp.ones(5, bool))
    t = demos.truncate(d, 3)
    np.testing.assert_array_equal(t.mask, [True, True, True, False, False])
    np.testing.assert_array_equal(t.obs[:, 0], [1, 2, 3, 0, 0])
    np.testing.assert_array_equal(t.actions[:, 0], [10, 11, 12, 0, 0])


def test_biased_demos_end_bias_away_from_the_goal(family):
    cfg = small("biased")
    ds = demos.generate(family, cfg)
    bias = demos.dataset_bias(cfg, 2)
    np.testing.assert_array_equal(bias, demos.bias_vector(jax.random.split(jax.random.PRNGKey(cfg.seed), 4)[1], 0.1, 2))
    goal = ds.task.targets[jnp.arange(20), ds.task.goal_idx]  # [N, 2]
    end = ds.demos.obs[:, :, -1, :2] / 5.0  # position (obs scale 5 per metre)
    np.testing.assert_allclose(end - goal[:, None], jnp.broadcast_to(bias, end.shape), atol=2e-3)
    assert not ds.success.any()


def test_bias_seed_keeps_a_direction_while_the_tasks_change(family):
    """A bias_seed draws the offset from that seed; everything else still comes from ``seed``."""
    base = small("biased")
    again = demos.generate(family, dataclasses.replace(base, bias_seed=base.seed))
    np.testing.assert_array_equal(again.demos.obs, demos.generate(family, base).demos.obs)
    new_seed = dataclasses.replace(base, seed=base.seed + 1)
    kept = dataclasses.replace(new_seed, bias_seed=base.seed)
    np.testing.assert_array_equal(demos.dataset_bias(kept, 2), demos.dataset_bias(base, 2))
    assert not np.allclose(demos.dataset_bias(new_seed, 2), demos.dataset_bias(base, 2))
    ds, fresh = demos.generate(family, kept), demos.generate(family, new_seed)
    np.testing.assert_array_equal(ds.task.targets, fresh.task.targets)  # seed 1's tasks, seed 0's bias
    goal = ds.task.targets[jnp.arange(20), ds.task.goal_idx]
    end = ds.demos.obs[:, :, -1, :2] / 5.0
    np.testing.assert_allclose(end - goal[:, None], jnp.broadcast_to(demos.dataset_bias(base, 2), end.shape), atol=2e-3)
    assert disk.dataset_name(kept) != disk.dataset_name(new_seed)
    # only biased demos aim with it: a mixed dataset's other demos stay as they were
    mixed = dataclasses.replace(new_seed, flaw="mixed")
    a, b = (demos.generate(family, m).demos.actions for m in (mixed, dataclasses.replace(mixed, bias_seed=base.seed)))
    same = (a == b).all(axis=(-2, -1))
    assert same.any() and not same.all()


def test_bias_as_trained_tells_another_experiments_demonstrator():
    base = small("biased")
    meta = lambda c: {"data_config": dataclasses.asdict(c)}  # noqa: E731
    new_seed = dataclasses.replace(base, seed=base.seed + 1)
    assert demos.bias_as_trained(base, meta(base), 2) is True
    assert demos.bias_as_trained(base, meta(dataclasses.replace(new_seed, bias_seed=base.seed)), 2) is True
    assert demos.bias_as_trained(base, meta(new_seed), 2) is False
    assert demos.bias_as_trained(base, meta(dataclasses.replace(new_seed, flaw="mixed")), 2) is False
    assert demos.bias_as_trained(base, meta(dataclasses.replace(new_seed, flaw="noisy")), 2) is None
    assert demos.bias_as_trained(base, {}, 2) is None  # given demos record no config
    assert demos.bias_as_trained(small("perfect"), meta(new_seed), 2) is None  # a run that trained on no offset
    old = {k: v for k, v in dataclasses.asdict(new_seed).items() if k != "bias_seed"}  # recorded before bias_seed
    assert demos.bias_as_trained(base, {"data_config": old}, 2) is False
    older = {**dataclasses.asdict(base), "action_noise": 0.1, "aim_noise": 0.02}  # recorded before they were constants
    assert demos.bias_as_trained(base, {"data_config": older}, 2) is True


def test_perfect_demos_succeed_and_truncated_are_masked(family):
    assert demos.generate(family, small("perfect")).success.all()
    ds = demos.generate(family, small("truncated", steps_left=7))
    assert ds.demos.mask.sum(-1).tolist() == [[7, 7]] * 20
    assert (ds.demos.actions[:, :, 7:] == 0).all()


def test_mixed_draws_several_flaws(family):
    ds = demos.generate(family, dataclasses.replace(small("mixed"), n_tasks=50))
    kept = ds.demos.mask.sum(-1)
    assert (kept == 30).any() and (kept == 50).any()  # truncated and untruncated demos
    assert ds.success.any() and not ds.success.all()  # perfect and flawed demos


def test_more_tasks_begin_with_the_fewer_tasks_dataset(family):
    """A dataset of 2N tasks starts with the N-task dataset's tasks and demos, so each fold's first tasks and
    a held-out evaluation's first episodes are the same (Table 2's +tasks2000 row, docs/experiment-log.md)."""
    cfg = small("mixed")
    few, more = (demos.generate(family, dataclasses.replace(cfg, n_tasks=n)) for n in (cfg.n_tasks, 2 * cfg.n_tasks))
    head = jax.tree.map(lambda x: np.asarray(x)[: cfg.n_tasks], more)
    for a, b in zip(jax.tree.leaves(few), jax.tree.leaves(head)):
        np.testing.assert_array_equal(np.asarray(a), b)
    assert not np.array_equal(np.asarray(more.task.targets)[cfg.n_tasks:], np.asarray(few.task.targets))


def test_gesture_is_refused_where_the_family_has_none(family):
    with pytest.raises(demos.DemoError, match="gesture"):
        demos.generate(family, small("gesture"))


def test_folds_are_disjoint_by_task(dataset, family):
    folds = [disk.load_fold(dataset, k, family) for k in range(disk.N_FOLDS)]
    ids = [set(np.asarray(f.task_id).tolist()) for f in folds]
    assert sum(map(len, ids)) == 20 and len(set().union(*ids)) == 20
    layouts = [{tuple(np.round(np.asarray(t), 6).ravel()) for t in f.task.targets} for f in folds]
    for i in range(len(layouts)):
        for j in range(i + 1, len(layouts)):
            assert not layouts[i] & layouts[j]


def test_fold_of_deals_round_robin():
    np.testing.assert_array_equal(disk.fold_of(np.arange(7)), [0, 1, 2, 3, 4, 0, 1])


def _copy(dataset, tmp_path):
    import shutil

    dst = tmp_path / "copy"
    shutil.copytree(dataset, dst)
    return dst


def _rewrite(path, fold, **changes):
    file = path / f"fold_{fold}.npz"
    with np.load(file) as z:
        arrays = {k: z[k] for k in z.files}
    for k, v in changes.items():
        if v is None:
            arrays.pop(k)
        else:
            arrays[k] = v(arrays[k]) if callable(v) else v
    np.savez(file, **arrays)


@pytest.mark.parametrize(
    "damage, field",
    [
        (lambda p: (p / "fold_1.npz").unlink(), "fold_1"),
        (lambda p: (p / "metadata.json").unlink(), "metadata.json"),
        (lambda p: _rewrite(p, 1, obs=lambda x: x[:, :, :-1]), "obs"),
        (lambda p: _rewrite(p, 1, obs=lambda x: x.astype(np.int32)), "obs"),
        (lambda p: _rewrite(p, 1, actions=lambda x: np.where(x == x.flat[3], np.nan, x)), "actions"),
        (lambda p: _rewrite(p, 1, actions=lambda x: x[..., :1]), "actions"),
        (lambda p: _rewrite(p, 1, mask=None), "mask"),
        (lambda p: _rewrite(p, 1, **{"task.goal_idx": None}), "task.goal_idx"),
        (lambda p: _rewrite(p, 1, mask=lambda m: np.concatenate([m[..., :5], ~m[..., 5:6], m[..., 6:]], -1)), "mask"),
        (lambda p: (p / "fold_1.npz").write_bytes((p / "fold_1.npz").read_bytes()[:200]), "fold_1"),
        (lambda p: _rewrite(p, 1, **{k: (lambda x: x[:0]) for k in ("obs", "actions", "mask", "task_id",
                                                                    "task.targets", "task.goal_idx", "success")}),
         "obs"),
    ],
)
def test_loader_names_file_and_field(dataset, family, tmp_path, damage, field):
    path = _copy(dataset, tmp_path)
    damage(path)
    with pytest.raises(demos.DemoError) as err:
        disk.load_fold(path, 1, family)
    assert f"'{field}'" in str(err.value) and str(path) in str(err.value)


@pytest.mark.parametrize("key, value", [("schema_version", 99), ("family", "reacher")])
def test_loader_checks_metadata(dataset, family, tmp_path, key, value):
    path = _copy(dataset, tmp_path)
    meta = json.loads((path / "metadata.json").read_text())
    meta[key] = value
    (path / "metadata.json").write_text(json.dumps(meta))
    with pytest.raises(demos.DemoError, match=key):
        disk.load_fold(path, 0, family)


def test_dataset_name_changes_with_flaw_parameters():
    assert disk.dataset_name(small("biased")) != disk.dataset_name(small("biased", bias=0.05))
    assert disk.dataset_name(small("biased")) == disk.dataset_name(small("biased"))
    assert disk.dataset_name(small("biased")) != disk.dataset_name(small("biased", expert_speed=0.5))
    assert disk.dataset_name(small("biased")) != disk.dataset_name(small("biased", expert_gain=10.0))


def test_a_dataset_name_hashes_only_the_fields_off_their_defaults():
    """A field at its default is not in the hash, so a field added at a neutral default renames no dataset."""
    cfg = small("biased")
    default = dataclasses.asdict(DataConfig())
    differ = {k: v for k, v in dataclasses.asdict(cfg).items() if v != default[k]}
    assert differ and "expert_speed" not in differ
    digest = hashlib.sha256(json.dumps({"schema_version": disk.SCHEMA_VERSION, **differ}, sort_keys=True).encode())
    assert disk.dataset_name(cfg) == f"point_nav-biased-{digest.hexdigest()[:10]}"


def test_expert_speed_scales_every_commanded_action(family):
    """A slower demonstrator: the same expert's actions times the speed; from the same start state its
    first action is exactly the speed times the full-speed one, and it covers less ground."""
    task = family.sample_task(jax.random.PRNGKey(0))
    flaw = demos._single_flaw("perfect", small(), jax.random.PRNGKey(1), jnp.zeros(2), family.horizon)
    full, _ = demos.record_demo(family, task, flaw, jax.random.PRNGKey(2))
    slow, _ = demos.record_demo(family, task, flaw, jax.random.PRNGKey(2), speed=0.25)
    np.testing.assert_allclose(slow.obs[0], full.obs[0])
    np.testing.assert_allclose(slow.actions[0], 0.25 * full.actions[0], rtol=1e-6)
    assert float(jnp.abs(slow.actions).max()) <= 0.25 + 1e-6
    moved = lambda d: float(jnp.linalg.norm(d.obs[5, :2] - d.obs[0, :2]))  # xy after 5 steps
    assert moved(slow) < 0.5 * moved(full)
    with pytest.raises(demos.DemoError, match="expert-speed"):
        demos.generate(family, small(expert_speed=0.0))


def test_expert_gain_makes_the_slow_demonstrator_head_for_the_goal_at_its_top_speed(family):
    """Gain 10 at speed 1/3 (point_nav-perfect-slow-direct): action = (1/3) clip(100 e) for the error e
    (m) to the goal, by hand from 3/s x 10 / 0.3 m/s; every axis is at the top speed 1/3 until it is within
    1 cm, so the approach keeps its pace, where the P-controller at gain 1 (clip(10 e) / 3) slows from 10 cm
    on.  Both end on the goal."""
    task = family.sample_task(jax.random.PRNGKey(3))
    flaw = demos._single_flaw("perfect", small(), jax.random.PRNGKey(1), jnp.zeros(2), family.horizon)
    direct, ok_direct = demos.record_demo(family, task, flaw, jax.random.PRNGKey(2), speed=1 / 3, gain=10.0)
    paced, ok_paced = demos.record_demo(family, task, flaw, jax.random.PRNGKey(2), speed=1 / 3)
    error = task.goal - direct.obs[:, :2] * HALF_WIDTH  # obs positions are in units of the half-width
    np.testing.assert_allclose(direct.actions, jnp.clip(100 * error, -1, 1) / 3, atol=1e-5)
    far = jnp.abs(error) > 0.011  # axes more than a step's reach (1 cm) from the goal
    assert bool(far[0].any())
    np.testing.assert_allclose(jnp.abs(direct.actions)[far], 1 / 3, rtol=1e-5)
    paced_error = task.goal - paced.obs[:, :2] * HALF_WIDTH
    np.testing.assert_allclose(paced.actions, jnp.clip(10 * paced_error, -1, 1) / 3, atol=1e-5)
    assert bool(((jnp.abs(paced.actions) < 0.3) & (jnp.abs(paced_error) > 0.011)).any())
    assert bool(ok_direct) and bool(ok_paced)


def test_expert_gain_needs_a_family_whose_expert_has_one():
    reacher = make("reacher")
    with pytest.raises(demos.DemoError, match="expert gain 2 .*no feedback gain"):
        demos.generate(reacher, DataConfig(family="reacher", flaw="perfect", n_tasks=5, n_demos=1, expert_gain=2.0))
    with pytest.raises(demos.DemoError, match="must be above 0"):
        demos.demonstrator(make("point_nav"), 0.0)


def test_two_runs_generating_the_same_dataset_at_once(tmp_path, monkeypatch):
    """A second process that finishes generating after the first wrote the dataset uses the first's
    copy (found: two train.py runs of one preset started together crashed on the rename)."""
    family, cfg = make("point_nav"), DataConfig(n_tasks=10)
    first = disk.ensure_dataset(family, cfg, tmp_path / "first")
    real_generate = demos.generate

    def generate_while_another_finishes(family, cfg):
        result = real_generate(family, cfg)
        shutil.copytree(first, tmp_path / "shared" / first.name)  # the other process wins the race
        return result

    monkeypatch.setattr(demos, "generate", generate_while_another_finishes)
    path = disk.ensure_dataset(family, cfg, tmp_path / "shared")
    assert path == tmp_path / "shared" / first.name and (path / "metadata.json").exists()
    assert [p.name for p in (tmp_path / "shared").iterdir()] == [first.name]  # no temp folder left
